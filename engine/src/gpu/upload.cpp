// ADFs onto the device: each one's GPU layout (format/gpu_layout.h: header, entry grid and nodes,
// corner-hash seeds, corner slots), one after the other, into three uniform texel buffers, as
// shaders/layout.h says ("Scenes").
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
Result<std::vector<GpuLayout>> encode_checked(std::span<const Adf> adfs) {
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
        auto layout = encode_gpu_layout(adf);
        if (!layout) return layout.error();
        if (auto valid = validate(*layout); !valid)
            return Error{"cannot upload " + which + ": " + valid.message(), ErrorKind::internal};
        encoded.push_back(std::move(layout.value()));
    }
    return encoded;
}

Result<PendingUpload> record_encoded(Context& context, std::span<const Adf> adfs, const std::vector<GpuLayout>& layouts,
                                     VkCommandBuffer cmd) {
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
        info.corner_base = std::uint32_t(std::min<std::uint64_t>(bases[2], 0xFFFFFFFFu));
        info.occupied_cells = occupied_cells(arrays);
        occupied_box(info.occupied_cells, info.occupied_min, info.occupied_max);
        gpu.adfs.push_back(std::move(info));
    }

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

    // One staging buffer for the three, each at a 16-byte aligned offset.
    VkDeviceSize offsets[3], total = 0;
    for (int part = 0; part < 3; ++part) {
        offsets[part] = total;
        total += (bytes[part].size() + 15) / 16 * 16;
    }
    auto staging = create_host_buffer(context, total, VK_BUFFER_USAGE_TRANSFER_SRC_BIT, "ADF staging buffer");
    if (!staging) return staging.error();
    upload.staging = staging->buffer;
    for (int part = 0; part < 3; ++part)
        std::memcpy(static_cast<std::uint8_t*>(staging->mapped) + offsets[part], bytes[part].data(),
                    bytes[part].size());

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

Result<PendingUpload> record_upload_adfs(Context& context, std::span<const Adf> adfs, VkCommandBuffer cmd) {
    auto layouts = encode_checked(adfs);
    if (!layouts) return layouts.error();
    return record_encoded(context, adfs, *layouts, cmd);
}

Result<PendingUpload> record_upload_adf(Context& context, const Adf& adf, VkCommandBuffer cmd) {
    return record_upload_adfs(context, std::span<const Adf>(&adf, 1), cmd);
}

void finish_upload(Context& context, PendingUpload& upload) { destroy_buffer(context, upload.staging); }

Result<GpuAdf> upload_adfs(Context& context, std::span<const Adf> adfs) {
    auto layouts = encode_checked(adfs);
    if (!layouts) return layouts.error();
    Result<PendingUpload> upload = Error{"not recorded", ErrorKind::internal};
    Result<void> done =
        submit_and_wait(context, [&](VkCommandBuffer cmd) { upload = record_encoded(context, adfs, *layouts, cmd); });
    if (!upload) return upload.error();
    finish_upload(context, *upload);
    if (!done) {
        destroy_gpu_adf(context, upload->adf);
        return Error{"uploading the ADF: " + done.message(), done.error().kind, done.error().vk_result};
    }
    return upload->adf;
}

Result<GpuAdf> upload_adf(Context& context, const Adf& adf) {
    return upload_adfs(context, std::span<const Adf>(&adf, 1));
}

void destroy_gpu_adf(Context& context, GpuAdf& adf) {
    destroy_buffer(context, adf.nodes);
    destroy_buffer(context, adf.buckets);
    destroy_buffer(context, adf.corners);
    adf.upload_id = 0;
}

}  // namespace vkadf
