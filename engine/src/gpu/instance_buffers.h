// The instance records and their BVH (shaders/layout.h, "Scenes") as every pass's binding holds
// them: the tracer's, the query's and the host lighting's. One device limit, one size, one
// format, wherever they are made.
#pragma once

#include <cstdint>

#include "vkadf/gpu.h"

namespace vkadf {

// Checks that a binding for up to max_instances instances fits this device (the instance texel
// buffer's maxTexelBufferElements, and the instance target's 24 bits); `binding` names it in
// the error ("a query binding").
Result<void> check_max_instances(const Context& context, std::uint32_t max_instances, const char* binding);

VkDeviceSize instance_buffer_bytes(std::uint32_t max_instances);
VkDeviceSize bvh_buffer_bytes(std::uint32_t max_instances);
inline constexpr VkFormat kInstanceTexelFormat = VK_FORMAT_R32G32B32A32_UINT;

// Device-local instance and BVH texel buffers, with their views, written by the pass's buffer
// updates in the command buffer (record_buffer_updates). On failure neither is left.
Result<void> create_instance_buffers(Context& context, std::uint32_t max_instances, GpuBuffer& instances,
                                     GpuBuffer& bvh, const char* what);

}  // namespace vkadf
