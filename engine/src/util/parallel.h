// A minimal parallel loop over [0, count) on the CPUs the process may use (hardware_threads),
// run by a pool of workers started once per process. Work is handed out in chunks through an
// atomic counter, so uneven items (cells near the surface) balance. Results must not depend on
// which thread ran a chunk.
#pragma once

#include <cstddef>
#include <functional>

namespace vkadf {

unsigned hardware_threads();
// body(begin, end) is called on disjoint ranges covering [0, count); returns when all ran.
void parallel_for(std::size_t count, std::size_t chunk, const std::function<void(std::size_t, std::size_t)>& body);

}  // namespace vkadf
