// The reference image: exact ray casting of the mesh with the same rays as the GPU tracer.
#pragma once

#include "vkadf/camera.h"
#include "vkadf/distance.h"
#include "vkadf/image.h"

namespace vkadf {

// Depth, normal and shaded colour of every pixel, on all hardware threads.
Result<Frame> render_exact(const ExactRayCaster& caster, const Camera& camera, int width, int height);

}  // namespace vkadf
