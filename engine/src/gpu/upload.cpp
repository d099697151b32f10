// An ADF onto the device: node words and leaf corner indices into storage buffers, corner
// samples (fp16) into a 3D image laid out as shaders/layout.h says.
#include <vector>

#include <glm/gtc/packing.hpp>

#include "gpu/resources.h"
#include "shaders/layout.h"
#include "vkadf/gpu.h"

namespace vkadf {

namespace {

// Channels per texel and the format (layout.h: "Corner samples in the 3D image"); tricubic
// uses two texels per corner, the others one.
std::uint32_t channels(Mode mode) { return mode == Mode::trilinear ? 1u : 4u; }
VkFormat corner_format(Mode mode) {
    return mode == Mode::trilinear ? VK_FORMAT_R16_SFLOAT : VK_FORMAT_R16G16B16A16_SFLOAT;
}

// The corner values as fp16 texels, texel t at linear index t (x fastest, then y, then z,
// which is the tight packing upload_image_3d takes). Per corner s the values_per_corner
// floats f, fx, fy, fz(, fxy, fxz, fyz, fxyz) fill its texels_per_corner texels channel by
// channel, so the values simply go in order; texels past the last corner stay 0.
std::vector<std::uint16_t> corner_texels(const Adf& adf, std::size_t texel_count) {
    std::vector<std::uint16_t> halves(texel_count * channels(adf.mode), 0);
    // upload_adf checked that halves.size() >= corner_values.size().
    for (std::size_t i = 0; i < adf.corner_values.size(); ++i)
        halves[i] = glm::packHalf1x16(adf.corner_values[i]);
    return halves;
}

}  // namespace

Result<GpuAdf> upload_adf(Context& context, const Adf& full) {
    if (auto valid = validate(full); !valid)
        return Error{"cannot upload the ADF: " + valid.message()};
    // Only what the tracer reads goes to the GPU (adf.h: compact_for_gpu).
    const Adf adf = compact_for_gpu(full);

    // Device limits that validate() cannot know about.
    const VkPhysicalDeviceLimits& limits = context.properties().limits;
    const VkDeviceSize node_bytes = adf.nodes.size() * sizeof(std::uint32_t);
    const VkDeviceSize leaf_bytes = adf.leaf_corners.size() * sizeof(std::uint32_t);
    for (auto [bytes, what] : {std::pair{node_bytes, "node"}, std::pair{leaf_bytes, "leaf"}})
        if (bytes > limits.maxStorageBufferRange)
            return Error{std::string("cannot upload the ADF: its ") + what + " buffer (" +
                         format_bytes(bytes) + ") exceeds " + context.device_name() +
                         "'s storage-buffer limit of " + format_bytes(limits.maxStorageBufferRange) +
                         "; build with a lower max level or a larger max error"};
    const glm::uvec3 e = corner_image_extent(adf);
    const VkExtent3D extent{e.x, e.y, e.z};
    // The texels go up as one tightly packed array, which is layout.h's texel order only if
    // rows are IMAGE_WIDTH long and slices, if more than one, IMAGE_HEIGHT rows high.
    if (e.x != layout::IMAGE_WIDTH || (e.z > 1 && e.y != layout::IMAGE_HEIGHT))
        return Error{"upload_adf: corner_image_extent() " + std::to_string(e.x) + "x" +
                     std::to_string(e.y) + "x" + std::to_string(e.z) +
                     " does not follow shaders/layout.h (width IMAGE_WIDTH, full slices)"};
    // One fp16 channel per stored value (values_per_corner == texels_per_corner * channels).
    const std::size_t texel_count = std::size_t(e.x) * e.y * e.z;
    if (texel_count * channels(adf.mode) < adf.corner_values.size())
        return Error{"upload_adf: corner_image_extent() is too small for the ADF's corners"};
    if (e.z > limits.maxImageDimension3D || e.x > limits.maxImageDimension3D ||
        e.y > limits.maxImageDimension3D)
        return Error{"cannot upload the ADF: its corner image (" + std::to_string(e.x) + "x" +
                     std::to_string(e.y) + "x" + std::to_string(e.z) + ") exceeds " +
                     context.device_name() + "'s 3D image limit of " +
                     std::to_string(limits.maxImageDimension3D) +
                     "; build with a lower max level or a larger max error"};

    GpuAdf gpu;
    gpu.mode = adf.mode;
    gpu.upload_id = context.next_upload_id();
    gpu.max_level = adf.max_level;
    gpu.root_min = adf.root_min;
    gpu.root_size = adf.root_size;
    gpu.bbox_min = adf.bbox_min;
    gpu.bbox_max = adf.bbox_max;

    // TRANSFER_SRC on everything: tests and tools read the ADF back to check it.
    const VkBufferUsageFlags usage =
        VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | VK_BUFFER_USAGE_TRANSFER_SRC_BIT;
    auto nodes = upload_buffer(context, adf.nodes.data(), node_bytes, usage, "ADF node buffer");
    if (!nodes) return nodes.error();
    gpu.nodes = *nodes;

    auto leaves =
        upload_buffer(context, adf.leaf_corners.data(), leaf_bytes, usage, "ADF leaf buffer");
    if (!leaves) {
        destroy_gpu_adf(context, gpu);
        return leaves.error();
    }
    gpu.leaves = *leaves;

    auto corners = create_image(context, VK_IMAGE_TYPE_3D, corner_format(adf.mode), extent,
                                VK_IMAGE_USAGE_SAMPLED_BIT | VK_IMAGE_USAGE_TRANSFER_DST_BIT |
                                    VK_IMAGE_USAGE_TRANSFER_SRC_BIT,
                                "ADF corner image");
    if (!corners) {
        destroy_gpu_adf(context, gpu);
        return corners.error();
    }
    gpu.corners = *corners;

    const std::vector<std::uint16_t> texels = corner_texels(adf, texel_count);
    if (auto s = upload_image_3d(context, gpu.corners, texels.data(),
                                 texels.size() * sizeof(std::uint16_t));
        !s) {
        destroy_gpu_adf(context, gpu);
        return Error{"uploading the ADF corner image: " + s.message()};
    }
    return gpu;
}

void destroy_gpu_adf(Context& context, GpuAdf& adf) {
    destroy_buffer(context, adf.nodes);
    destroy_buffer(context, adf.leaves);
    destroy_image(context, adf.corners);
    adf.upload_id = 0;
}

}  // namespace vkadf
