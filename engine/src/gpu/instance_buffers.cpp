#include "gpu/instance_buffers.h"

#include <algorithm>
#include <string>

#include "gpu/resources.h"
#include "shaders/layout.h"

namespace vkadf {

namespace L = layout;

constexpr VkDeviceSize kTexelBytes = 16;  // one uvec4

Result<void> check_max_instances(const Context& context, std::uint32_t max_instances, const char* binding) {
    const std::uint32_t max_texels = context.properties().limits.maxTexelBufferElements;
    const std::uint64_t most = std::min<std::uint64_t>(L::MAX_INSTANCES, max_texels / L::INSTANCE_TEXELS);
    if (max_instances < 1 || max_instances > most)
        return Error{std::string(binding) + " holds 1.." + std::to_string(most) + " instances on this device, not " +
                         std::to_string(max_instances),
                     ErrorKind::limit};
    return success();
}

VkDeviceSize instance_buffer_bytes(std::uint32_t max_instances) {
    return VkDeviceSize(max_instances) * L::INSTANCE_TEXELS * kTexelBytes;
}

VkDeviceSize bvh_buffer_bytes(std::uint32_t max_instances) {
    return VkDeviceSize(2 * std::uint64_t(max_instances) - 1) * L::BVH_NODE_TEXELS * kTexelBytes;
}

Result<void> create_instance_buffers(Context& context, std::uint32_t max_instances, GpuBuffer& instances,
                                     GpuBuffer& bvh, const char* what) {
    const std::string names[2] = {std::string(what) + " instance buffer", std::string(what) + " instance BVH buffer"};
    GpuBuffer* buffers[2] = {&instances, &bvh};
    const VkDeviceSize bytes[2] = {instance_buffer_bytes(max_instances), bvh_buffer_bytes(max_instances)};
    for (int k = 0; k < 2; ++k) {
        auto made = create_buffer(context, bytes[k],
                                  VK_BUFFER_USAGE_UNIFORM_TEXEL_BUFFER_BIT | VK_BUFFER_USAGE_TRANSFER_DST_BIT,
                                  VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT, names[k].c_str());
        Result<void> s = made ? success() : Result<void>(made.error());
        if (made) {
            *buffers[k] = *made;
            s = create_texel_view(context, *buffers[k], kInstanceTexelFormat, names[k].c_str());
        }
        if (!s) {
            destroy_buffer(context, instances);
            destroy_buffer(context, bvh);
            return s;
        }
    }
    return success();
}

}  // namespace vkadf
