// Internal variant of DistanceOracle::create, for measurements: with `unsigned_only` the oracle
// skips the sign (distance >= 0, gradient points away from the surface), which isolates the cost
// of the closest-point search from that of the winding number.
#pragma once

#include "vkadf/distance.h"

namespace vkadf {

Result<std::unique_ptr<DistanceOracle>> create_distance_oracle(const Mesh& mesh, SignMethod sign, bool unsigned_only);

}  // namespace vkadf
