// The engine's analytic sphere oracle (vkadf/analytic.h), for tests: exact answers with no
// mesh in the way.
#pragma once

#include <memory>

#include <gtest/gtest.h>

#include "vkadf/analytic.h"

namespace vkadf::test {

inline std::unique_ptr<DistanceOracle> sphere_oracle(glm::dvec3 centre, double radius) {
    auto oracle = make_sphere_oracle(centre, radius);
    EXPECT_TRUE(oracle.ok()) << (oracle.ok() ? "" : oracle.message());
    return oracle.ok() ? std::move(oracle.value()) : nullptr;
}

}  // namespace vkadf::test
