// ADFs onto the device: each one's GPU layout (format/gpu_layout.h: header, entry grid and nodes,
// corner-hash seeds, corner slots), one after the other, into three uniform texel buffers, as
// shaders/layout.h says ("Scenes"); on the image path the corner bricks of all of them into one
// 3D image instead of the hash.
#include <algorithm>
#include <cstring>
#include <string>
#include <vector>

#include "format/gpu_layout.h"
#include "gpu/context_internal.h"
#include "gpu/resources.h"
#include "shaders/layout.h"
#include "vkadf/gpu.h"

namespace vkadf {

namespace {

// Every ADF in the GPU layout, every index the shaders will follow checked once more on what is
// actually uploaded; before anything is created or recorded.
Result<std::vector<GpuLayout>> encode_checked(std::span<const Adf> adfs, CornerPath corner_path) {
    if (adfs.empty()) return Error{"cannot upload: no ADF given", ErrorKind::invalid_argument};
    std::vector<GpuLayout> encoded;
    encoded.reserve(adfs.size());
    for (std::size_t a = 0; a < adfs.size(); ++a) {
        const std::string which = adfs.size() > 1 ? "ADF " + std::to_string(a) : "the ADF";
        const Adf& adf = adfs[a];
        if (adf.mode != adfs[0].mode || adf.gradients != adfs[0].gradients)
            return Error{"cannot upload " + which + ": it is " + to_string(adf.mode) + "/" + to_string(adf.gradients) +
                             ", and ADF 0 is " + to_string(adfs[0].mode) + "/" + to_string(adfs[0].gradients) +
                             "; the ADFs traced together must share their reconstruction mode and gradient format",
                         ErrorKind::invalid_argument};
        if (auto valid = validate(adf); !valid)
            return Error{"cannot upload " + which + ": " + valid.message(), valid.error().kind};
        auto layout = encode_gpu_layout(adf, corner_path);
        if (!layout) return layout.error();
        if (auto valid = validate(*layout); !valid)
            return Error{"cannot upload " + which + ": " + valid.message(), ErrorKind::internal};
        encoded.push_back(std::move(layout.value()));
    }
    return encoded;
}

// The brick image's texels (layout.h: "bricks in a 3D image"), the ADFs' bricks one after the
// other from brick 0.
std::vector<std::uint8_t> brick_texels(const std::vector<GpuLayout>& layouts, Mode mode, Gradients gradients,
                                       const BrickImageShape& shape) {
    namespace L = layout;
    const std::uint32_t halves = L::brick_corner_halves(std::uint32_t(mode), std::uint32_t(gradients));
    const glm::uvec3 e = shape.extent;
    std::vector<std::uint16_t> texels(std::size_t(e.x) * e.y * e.z * halves, 0);
    std::uint32_t base = 0;
    for (const GpuLayout& gpu : layouts) {
        for (std::uint32_t b = 0; b < gpu.brick_count; ++b)
            for (std::uint32_t k = 0; k < L::BRICK_SIDE; ++k)
                for (std::uint32_t j = 0; j < L::BRICK_SIDE; ++j)
                    for (std::uint32_t i = 0; i < L::BRICK_SIDE; ++i) {
                        const glm::uvec3 p = L::brick_corner(base + b, shape.row_shift_x, shape.row_shift_y, {i, j, k});
                        const std::size_t from =
                            ((std::size_t(b) * L::BRICK_SIDE + k) * L::BRICK_SIDE + j) * L::BRICK_SIDE + i;
                        const std::size_t to = p.x + e.x * (p.y + std::size_t(e.y) * p.z);
                        std::copy_n(&gpu.bricks[from * halves], halves, &texels[to * halves]);
                    }
        base += gpu.brick_count;
    }
    std::vector<std::uint8_t> bytes(texels.size() * 2);
    std::memcpy(bytes.data(), texels.data(), bytes.size());
    return bytes;
}

Result<PendingUpload> record_encoded(Context& context, std::span<const Adf> adfs, const std::vector<GpuLayout>& layouts,
                                     CornerPath corner_path, VkCommandBuffer cmd) {
    const Mode mode = adfs[0].mode;
    const Gradients gradients = adfs[0].gradients;
    const VkFormat corner_format = layout::corner_texel_uints(std::uint32_t(mode), std::uint32_t(gradients)) == 2
                                       ? VK_FORMAT_R32G32_UINT
                                       : VK_FORMAT_R32_UINT;
    // The three buffers' contents, each ADF's part starting at a whole texel of its view.
    std::vector<std::uint8_t> bytes[3];
    const VkFormat formats[3] = {VK_FORMAT_R32G32_UINT, VK_FORMAT_R32_UINT, corner_format};
    PendingUpload upload;
    GpuAdf& gpu = upload.adf;
    gpu.mode = mode;
    gpu.gradients = gradients;
    gpu.corner_path = corner_path;
    std::uint64_t bricks = 0;  // before each ADF: its first brick
    for (std::size_t a = 0; a < adfs.size(); ++a) {
        const GpuLayout& arrays = layouts[a];
        const std::vector<std::uint8_t> node_bytes = arrays.node_buffer();
        const std::uint8_t* data[3] = {node_bytes.data(), reinterpret_cast<const std::uint8_t*>(arrays.buckets.data()),
                                       reinterpret_cast<const std::uint8_t*>(arrays.corners.data())};
        const std::size_t sizes[3] = {node_bytes.size(), arrays.bucket_bytes(), arrays.corner_bytes()};
        std::uint64_t bases[3];
        for (int part = 0; part < 3; ++part) {
            const std::size_t texel = texel_bytes(formats[part]);
            bytes[part].resize((bytes[part].size() + texel - 1) / texel * texel, 0);
            bases[part] = bytes[part].size() / texel;
            bytes[part].insert(bytes[part].end(), data[part], data[part] + sizes[part]);
        }
        GpuAdfInfo info;
        const Adf& adf = adfs[a];
        info.max_level = adf.max_level;
        info.root_min = adf.root_min;
        info.root_size = adf.root_size;
        info.bbox_min = adf.bbox_min;
        info.bbox_max = adf.bbox_max;
        info.node_base = std::uint32_t(std::min<std::uint64_t>(bases[0], 0xFFFFFFFFu));
        info.bucket_base = std::uint32_t(std::min<std::uint64_t>(bases[1], 0xFFFFFFFFu));
        info.corner_base =
            std::uint32_t(std::min<std::uint64_t>(corner_path == CornerPath::image ? bricks : bases[2], 0xFFFFFFFFu));
        bricks += arrays.brick_count;
        info.occupied_cells = occupied_cells(arrays);
        occupied_box(info.occupied_cells, info.occupied_min, info.occupied_max);
        gpu.adfs.push_back(std::move(info));
    }

    // The image path's buffers hold no hash: a texel of zeros stands in (a buffer cannot be empty).
    for (int part = 0; part < 3; ++part)
        if (bytes[part].empty()) bytes[part].resize(texel_bytes(formats[part]), 0);
    // The brick image, or its 1x1x1 stand-in on the hash path (the descriptor must be valid).
    const bool image_path = corner_path == CornerPath::image;
    const VkFormat image_format = image_path ? brick_format(mode, gradients) : VK_FORMAT_R16_UINT;
    BrickImageShape shape;
    shape.extent = glm::uvec3(1u);
    if (image_path) {
        const std::uint32_t max_side = context.properties().limits.maxImageDimension3D;
        auto fits = brick_image_shape(bricks, max_side);
        if (!fits)
            return Error{"cannot upload the ADF" + std::string(adfs.size() > 1 ? "s" : "") + " with image corners on " +
                             context.device_name() + ": " + fits.message(),
                         ErrorKind::limit};
        shape = *fits;
    }
    const std::vector<std::uint8_t> image_bytes =
        image_path ? brick_texels(layouts, mode, gradients, shape) : std::vector<std::uint8_t>(2, 0);

    // Device limits that validate() cannot know about, before anything is allocated.
    const char* names[3] = {"node buffer", "corner-hash buffer", "corner buffer"};
    const std::string whose = adfs.size() > 1 ? "their " : "its ";
    const std::uint32_t max_texels = context.properties().limits.maxTexelBufferElements;
    for (int part = 0; part < 3; ++part)
        if (bytes[part].size() / texel_bytes(formats[part]) > max_texels)
            return Error{"cannot upload the ADF" + std::string(adfs.size() > 1 ? "s: " : ": ") + whose + names[part] +
                             " (" + format_bytes(bytes[part].size()) + ") exceeds " + context.device_name() +
                             "'s texel-buffer limit (maxTexelBufferElements) of " + std::to_string(max_texels) +
                             " texels; build with a lower max level or a larger max error",
                         ErrorKind::limit};
    gpu.upload_id = next_upload_id(context);

    // One staging buffer for the three and the image, each at a 16-byte aligned offset.
    VkDeviceSize offsets[3], total = 0;
    for (int part = 0; part < 3; ++part) {
        offsets[part] = total;
        total += (bytes[part].size() + 15) / 16 * 16;
    }
    const VkDeviceSize image_offset = total;
    total += image_bytes.size();
    auto staging = create_host_buffer(context, total, VK_BUFFER_USAGE_TRANSFER_SRC_BIT, "ADF staging buffer");
    if (!staging) return staging.error();
    upload.staging = staging->buffer;
    for (int part = 0; part < 3; ++part)
        std::memcpy(static_cast<std::uint8_t*>(staging->mapped) + offsets[part], bytes[part].data(),
                    bytes[part].size());
    std::memcpy(static_cast<std::uint8_t*>(staging->mapped) + image_offset, image_bytes.data(), image_bytes.size());

    // TRANSFER_SRC on everything: tests and tools read the ADF back to check it.
    const VkBufferUsageFlags usage =
        VK_BUFFER_USAGE_UNIFORM_TEXEL_BUFFER_BIT | VK_BUFFER_USAGE_TRANSFER_SRC_BIT | VK_BUFFER_USAGE_TRANSFER_DST_BIT;
    GpuBuffer GpuAdf::*buffers[3] = {&GpuAdf::nodes, &GpuAdf::buckets, &GpuAdf::corners};
    for (int part = 0; part < 3; ++part) {
        const std::string what = std::string("ADF ") + names[part];
        auto buffer =
            create_buffer(context, bytes[part].size(), usage, VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT, what.c_str());
        if (!buffer) {
            finish_upload(context, upload);
            destroy_gpu_adf(context, gpu);
            return buffer.error();
        }
        gpu.*buffers[part] = *buffer;
        if (Result<void> viewed = create_texel_view(context, gpu.*buffers[part], formats[part], what.c_str());
            !viewed) {
            finish_upload(context, upload);
            destroy_gpu_adf(context, gpu);
            return Error{"cannot upload the ADF: " + viewed.message(), viewed.error().kind, viewed.error().vk_result};
        }
    }
    auto image =
        create_image(context, VK_IMAGE_TYPE_3D, image_format, {shape.extent.x, shape.extent.y, shape.extent.z},
                     VK_IMAGE_USAGE_SAMPLED_BIT | VK_IMAGE_USAGE_TRANSFER_DST_BIT | VK_IMAGE_USAGE_TRANSFER_SRC_BIT,
                     image_path ? "ADF corner-brick image" : "ADF corner-image stand-in");
    if (!image) {
        finish_upload(context, upload);
        destroy_gpu_adf(context, gpu);
        return Error{"cannot upload the ADF: " + image.message(), image.error().kind, image.error().vk_result};
    }
    gpu.corner_image = *image;
    gpu.corner_image_texel_bytes = image_path ? image_bytes.size() : 0;
    record_image_upload(cmd, gpu.corner_image, upload.staging.buffer, image_offset);
    for (int part = 0; part < 3; ++part) {
        VkBufferCopy region{offsets[part], 0, bytes[part].size()};
        const VkBuffer dst = (gpu.*buffers[part]).buffer;
        vkCmdCopyBuffer(cmd, upload.staging.buffer, dst, 1, &region);
        buffer_barrier(cmd, dst, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_WRITE_BIT,
                       VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_ACCESS_SHADER_READ_BIT);
    }
    return upload;
}

}  // namespace

const char* to_string(CornerPath path) { return path == CornerPath::image ? "image" : "hash"; }

Result<CornerPath> parse_corner_path(const std::string& text) {
    if (text == "hash") return CornerPath::hash;
    if (text == "image") return CornerPath::image;
    return Error{"unknown corner path '" + text + "' (hash or image)", ErrorKind::invalid_argument};
}

CornerPath preferred_corner_path(VkPhysicalDeviceType type) {
    return type == VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU || type == VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU
               ? CornerPath::image
               : CornerPath::hash;
}

CornerPath preferred_corner_path(const Context& context) {
    return preferred_corner_path(context.properties().deviceType);
}

Result<PendingUpload> record_upload_adfs(Context& context, std::span<const Adf> adfs, CornerPath corner_path,
                                         VkCommandBuffer cmd) {
    auto layouts = encode_checked(adfs, corner_path);
    if (!layouts) return layouts.error();
    return record_encoded(context, adfs, *layouts, corner_path, cmd);
}

Result<PendingUpload> record_upload_adfs(Context& context, std::span<const Adf> adfs, VkCommandBuffer cmd) {
    return record_upload_adfs(context, adfs, preferred_corner_path(context), cmd);
}

Result<PendingUpload> record_upload_adf(Context& context, const Adf& adf, VkCommandBuffer cmd) {
    return record_upload_adfs(context, std::span<const Adf>(&adf, 1), cmd);
}

void finish_upload(Context& context, PendingUpload& upload) { destroy_buffer(context, upload.staging); }

Result<GpuAdf> upload_adfs(Context& context, std::span<const Adf> adfs) {
    return upload_adfs(context, adfs, preferred_corner_path(context));
}

Result<GpuAdf> upload_adfs(Context& context, std::span<const Adf> adfs, CornerPath corner_path) {
    auto layouts = encode_checked(adfs, corner_path);
    if (!layouts) return layouts.error();
    Result<PendingUpload> upload = Error{"not recorded", ErrorKind::internal};
    Result<void> done = submit_and_wait(
        context, [&](VkCommandBuffer cmd) { upload = record_encoded(context, adfs, *layouts, corner_path, cmd); });
    if (!upload) return upload.error();
    finish_upload(context, *upload);
    if (!done) {
        destroy_gpu_adf(context, upload->adf);
        return Error{"uploading the ADF: " + done.message(), done.error().kind, done.error().vk_result};
    }
    return upload->adf;
}

Result<GpuAdf> upload_adf(Context& context, const Adf& adf, CornerPath corner_path) {
    return upload_adfs(context, std::span<const Adf>(&adf, 1), corner_path);
}

Result<GpuAdf> upload_adf(Context& context, const Adf& adf) {
    return upload_adfs(context, std::span<const Adf>(&adf, 1));
}

void destroy_gpu_adf(Context& context, GpuAdf& adf) {
    destroy_buffer(context, adf.nodes);
    destroy_buffer(context, adf.buckets);
    destroy_buffer(context, adf.corners);
    destroy_image(context, adf.corner_image);
    adf.corner_image_texel_bytes = 0;
    adf.upload_id = 0;
}

}  // namespace vkadf
