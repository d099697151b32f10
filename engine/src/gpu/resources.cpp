// Buffers, images, barriers, uploads and read-backs (see resources.h for the conventions).
#include "gpu/context_internal.h"
#include "gpu/resources.h"

#include <cstdio>
#include <cstring>

namespace vkadf {

// ---- Errors ---------------------------------------------------------------------------------

const char* vk_result_name(VkResult result) {
    switch (result) {
#define VKADF_CASE(name) \
    case name: return #name;
        VKADF_CASE(VK_SUCCESS)
        VKADF_CASE(VK_NOT_READY)
        VKADF_CASE(VK_TIMEOUT)
        VKADF_CASE(VK_EVENT_SET)
        VKADF_CASE(VK_EVENT_RESET)
        VKADF_CASE(VK_INCOMPLETE)
        VKADF_CASE(VK_SUBOPTIMAL_KHR)
        VKADF_CASE(VK_ERROR_OUT_OF_HOST_MEMORY)
        VKADF_CASE(VK_ERROR_OUT_OF_DEVICE_MEMORY)
        VKADF_CASE(VK_ERROR_INITIALIZATION_FAILED)
        VKADF_CASE(VK_ERROR_DEVICE_LOST)
        VKADF_CASE(VK_ERROR_MEMORY_MAP_FAILED)
        VKADF_CASE(VK_ERROR_LAYER_NOT_PRESENT)
        VKADF_CASE(VK_ERROR_EXTENSION_NOT_PRESENT)
        VKADF_CASE(VK_ERROR_FEATURE_NOT_PRESENT)
        VKADF_CASE(VK_ERROR_INCOMPATIBLE_DRIVER)
        VKADF_CASE(VK_ERROR_TOO_MANY_OBJECTS)
        VKADF_CASE(VK_ERROR_FORMAT_NOT_SUPPORTED)
        VKADF_CASE(VK_ERROR_FRAGMENTED_POOL)
        VKADF_CASE(VK_ERROR_UNKNOWN)
        VKADF_CASE(VK_ERROR_OUT_OF_POOL_MEMORY)
        VKADF_CASE(VK_ERROR_INVALID_EXTERNAL_HANDLE)
        VKADF_CASE(VK_ERROR_FRAGMENTATION)
        VKADF_CASE(VK_ERROR_SURFACE_LOST_KHR)
        VKADF_CASE(VK_ERROR_NATIVE_WINDOW_IN_USE_KHR)
        VKADF_CASE(VK_ERROR_OUT_OF_DATE_KHR)
        VKADF_CASE(VK_ERROR_VALIDATION_FAILED_EXT)
#undef VKADF_CASE
        default: break;
    }
    static thread_local char text[32];
    std::snprintf(text, sizeof text, "VkResult(%d)", static_cast<int>(result));
    return text;
}

Result<void> vk_check(VkResult result, const std::string& what) {
    if (result == VK_SUCCESS) return success();
    std::string message = what + " failed: " + vk_result_name(result);
    if (result == VK_ERROR_DEVICE_LOST) message += " (the driver gave up on the device; recreate the context)";
    ErrorKind kind = ErrorKind::vulkan;
    if (result == VK_ERROR_DEVICE_LOST) kind = ErrorKind::device_lost;
    if (result == VK_ERROR_OUT_OF_HOST_MEMORY || result == VK_ERROR_OUT_OF_DEVICE_MEMORY)
        kind = ErrorKind::out_of_memory;
    return Error{message, kind, std::int32_t(result)};
}

std::string format_bytes(std::uint64_t bytes) {
    char text[32];
    if (bytes < 1024)
        std::snprintf(text, sizeof text, "%llu B", static_cast<unsigned long long>(bytes));
    else if (bytes < 1024ull * 1024)
        std::snprintf(text, sizeof text, "%.1f KiB", bytes / 1024.0);
    else if (bytes < 1024ull * 1024 * 1024)
        std::snprintf(text, sizeof text, "%.1f MiB", bytes / (1024.0 * 1024.0));
    else
        std::snprintf(text, sizeof text, "%.2f GiB", bytes / (1024.0 * 1024.0 * 1024.0));
    return text;
}

namespace {

// Allocates memory for `requirements` from a type with `properties` (or, if given, first
// tries `preferred` on top of them). The error says what it was for and how big.
Result<VkDeviceMemory> allocate_memory(Context& context, const VkMemoryRequirements& requirements,
                                       VkMemoryPropertyFlags properties, VkMemoryPropertyFlags preferred,
                                       const char* what) {
    auto type = find_memory_type(context, requirements.memoryTypeBits, properties | preferred);
    if (!type && preferred) type = find_memory_type(context, requirements.memoryTypeBits, properties);
    if (!type) return Error{std::string("cannot allocate the ") + what + ": " + type.message()};
    VkMemoryAllocateInfo info{};
    info.sType = VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO;
    info.allocationSize = requirements.size;
    info.memoryTypeIndex = *type;
    VkDeviceMemory memory = VK_NULL_HANDLE;
    const VkResult r = vkAllocateMemory(context.device(), &info, context.allocator(), &memory);
    if (r != VK_SUCCESS) {
        std::string message = std::string("allocating ") + format_bytes(requirements.size) + " of GPU memory for the " +
                              what + " failed: " + vk_result_name(r);
        if (r == VK_ERROR_OUT_OF_DEVICE_MEMORY || r == VK_ERROR_OUT_OF_HOST_MEMORY)
            message += " (free other GPU resources, or use a smaller ADF / image)";
        return Error{message};
    }
    return memory;
}

}  // namespace

// ---- Buffers --------------------------------------------------------------------------------

namespace {

Result<GpuBuffer> create_buffer_with(Context& context, VkDeviceSize size, VkBufferUsageFlags usage,
                                     VkMemoryPropertyFlags properties, VkMemoryPropertyFlags preferred,
                                     const char* what) {
    if (size == 0) return Error{std::string("cannot create the ") + what + ": it would be empty"};
    GpuBuffer buffer;
    buffer.size = size;
    VkBufferCreateInfo info{};
    info.sType = VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO;
    info.size = size;
    info.usage = usage;
    info.sharingMode = VK_SHARING_MODE_EXCLUSIVE;
    if (auto s = vk_check(vkCreateBuffer(context.device(), &info, context.allocator(), &buffer.buffer),
                          std::string("vkCreateBuffer (") + what + ", " + format_bytes(size) + ")");
        !s)
        return s.error();
    VkMemoryRequirements requirements;
    vkGetBufferMemoryRequirements(context.device(), buffer.buffer, &requirements);
    auto memory = allocate_memory(context, requirements, properties, preferred, what);
    if (!memory) {
        destroy_buffer(context, buffer);
        return memory.error();
    }
    buffer.memory = *memory;
    if (auto s = vk_check(vkBindBufferMemory(context.device(), buffer.buffer, buffer.memory, 0),
                          std::string("vkBindBufferMemory (") + what + ")");
        !s) {
        destroy_buffer(context, buffer);
        return s.error();
    }
    return buffer;
}

}  // namespace

Result<GpuBuffer> create_buffer(Context& context, VkDeviceSize size, VkBufferUsageFlags usage,
                                VkMemoryPropertyFlags properties, const char* what) {
    return create_buffer_with(context, size, usage, properties, 0, what);
}

void destroy_buffer(Context& context, GpuBuffer& buffer) {
    if (buffer.view) vkDestroyBufferView(context.device(), buffer.view, context.allocator());
    if (buffer.buffer) vkDestroyBuffer(context.device(), buffer.buffer, context.allocator());
    if (buffer.memory) vkFreeMemory(context.device(), buffer.memory, context.allocator());
    buffer = GpuBuffer{};
}

Result<void> create_texel_view(Context& context, GpuBuffer& buffer, VkFormat format, const char* what) {
    const std::uint32_t bytes_per_texel = texel_bytes(format);
    if (bytes_per_texel == 0 || buffer.size % bytes_per_texel != 0)
        return Error{std::string("cannot view the ") + what + " as texels: its size is not a whole number of texels"};
    VkFormatProperties properties{};
    vkGetPhysicalDeviceFormatProperties(context.physical_device(), format, &properties);
    if (!(properties.bufferFeatures & VK_FORMAT_FEATURE_UNIFORM_TEXEL_BUFFER_BIT))
        return Error{context.device_name() + " cannot read format " + std::to_string(int(format)) +
                     " from a uniform texel buffer, which vkadf needs for the " + what};
    VkBufferViewCreateInfo info{};
    info.sType = VK_STRUCTURE_TYPE_BUFFER_VIEW_CREATE_INFO;
    info.buffer = buffer.buffer;
    info.format = format;
    info.offset = 0;
    info.range = VK_WHOLE_SIZE;
    return vk_check(vkCreateBufferView(context.device(), &info, context.allocator(), &buffer.view),
                    std::string("vkCreateBufferView (") + what + ")");
}

Result<HostBuffer> create_host_buffer(Context& context, VkDeviceSize size, VkBufferUsageFlags usage, const char* what) {
    // Coherent: writes need no flush, reads no invalidate. Cached: CPU reads of results are
    // not uncached reads (a big difference on discrete GPUs; none on lavapipe).
    auto created = create_buffer_with(context, size, usage,
                                      VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT | VK_MEMORY_PROPERTY_HOST_COHERENT_BIT,
                                      VK_MEMORY_PROPERTY_HOST_CACHED_BIT, what);
    if (!created) return created.error();
    HostBuffer host;
    host.buffer = *created;
    if (auto s = vk_check(vkMapMemory(context.device(), host.buffer.memory, 0, VK_WHOLE_SIZE, 0, &host.mapped),
                          std::string("vkMapMemory (") + what + ", " + format_bytes(size) + ")");
        !s) {
        host.mapped = nullptr;
        destroy_buffer(context, host.buffer);
        return s.error();
    }
    return host;
}

void destroy_host_buffer(Context& context, HostBuffer& buffer) {
    // vkFreeMemory unmaps implicitly.
    destroy_buffer(context, buffer.buffer);
    buffer.mapped = nullptr;
}

void buffer_barrier(VkCommandBuffer cmd, VkBuffer buffer, VkPipelineStageFlags src_stage, VkAccessFlags src_access,
                    VkPipelineStageFlags dst_stage, VkAccessFlags dst_access) {
    VkBufferMemoryBarrier barrier{};
    barrier.sType = VK_STRUCTURE_TYPE_BUFFER_MEMORY_BARRIER;
    barrier.srcAccessMask = src_access;
    barrier.dstAccessMask = dst_access;
    barrier.srcQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED;
    barrier.dstQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED;
    barrier.buffer = buffer;
    barrier.offset = 0;
    barrier.size = VK_WHOLE_SIZE;
    vkCmdPipelineBarrier(cmd, src_stage, dst_stage, 0, 0, nullptr, 1, &barrier, 0, nullptr);
}

void record_buffer_updates(VkCommandBuffer cmd, std::span<const BufferUpdate> updates) {
    vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_PIPELINE_STAGE_TRANSFER_BIT, 0, 0, nullptr, 0,
                         nullptr, 0, nullptr);
    constexpr std::size_t kUpdateLimit = 65536;  // vkCmdUpdateBuffer's most bytes per call
    for (const BufferUpdate& u : updates)
        for (std::size_t offset = 0; offset < u.bytes; offset += kUpdateLimit)
            vkCmdUpdateBuffer(cmd, u.buffer, offset, std::min(kUpdateLimit, u.bytes - offset),
                              static_cast<const std::uint8_t*>(u.data) + offset);
    for (const BufferUpdate& u : updates)
        buffer_barrier(cmd, u.buffer, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_WRITE_BIT,
                       VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_ACCESS_SHADER_READ_BIT);
}

Result<GpuBuffer> upload_buffer(Context& context, const void* data, VkDeviceSize size, VkBufferUsageFlags usage,
                                const char* what) {
    if (data == nullptr && size > 0) return Error{std::string("cannot upload the ") + what + ": no data given"};
    const std::string staging_what = std::string("staging buffer for the ") + what;
    auto staging = create_host_buffer(context, size, VK_BUFFER_USAGE_TRANSFER_SRC_BIT, staging_what.c_str());
    if (!staging) return staging.error();
    std::memcpy(staging->mapped, data, size);

    auto buffer = create_buffer(context, size, usage | VK_BUFFER_USAGE_TRANSFER_DST_BIT,
                                VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT, what);
    if (!buffer) {
        destroy_host_buffer(context, *staging);
        return buffer.error();
    }
    const VkBuffer src = staging->buffer.buffer, dst = buffer->buffer;
    auto done = submit_and_wait(context, [&](VkCommandBuffer cmd) {
        VkBufferCopy region{0, 0, size};
        vkCmdCopyBuffer(cmd, src, dst, 1, &region);
        buffer_barrier(cmd, dst, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_WRITE_BIT,
                       VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_ACCESS_SHADER_READ_BIT);
    });
    destroy_host_buffer(context, *staging);
    if (!done) {
        destroy_buffer(context, *buffer);
        return Error{std::string("uploading the ") + what + ": " + done.message()};
    }
    return buffer;
}

Result<void> read_buffer(Context& context, const GpuBuffer& buffer, std::vector<std::uint8_t>& out) {
    auto staging = create_host_buffer(context, buffer.size, VK_BUFFER_USAGE_TRANSFER_DST_BIT, "read-back buffer");
    if (!staging) return staging.error();
    const VkBuffer dst = staging->buffer.buffer;
    auto done = submit_and_wait(context, [&](VkCommandBuffer cmd) {
        // ALL_COMMANDS/MEMORY_WRITE: whatever wrote it before (shader, transfer), in this or
        // an earlier submission.
        buffer_barrier(cmd, buffer.buffer, VK_PIPELINE_STAGE_ALL_COMMANDS_BIT, VK_ACCESS_MEMORY_WRITE_BIT,
                       VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_READ_BIT);
        VkBufferCopy region{0, 0, buffer.size};
        vkCmdCopyBuffer(cmd, buffer.buffer, dst, 1, &region);
        buffer_barrier(cmd, dst, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_WRITE_BIT,
                       VK_PIPELINE_STAGE_HOST_BIT, VK_ACCESS_HOST_READ_BIT);
    });
    if (done) {
        const auto* bytes = static_cast<const std::uint8_t*>(staging->mapped);
        out.assign(bytes, bytes + buffer.size);
    }
    destroy_host_buffer(context, *staging);
    if (!done) return Error{"reading back a buffer: " + done.message()};
    return success();
}

// ---- Images ---------------------------------------------------------------------------------

std::uint32_t texel_bytes(VkFormat format) {
    switch (format) {
        case VK_FORMAT_R8_UNORM:
        case VK_FORMAT_R8_UINT: return 1;
        case VK_FORMAT_R16_SFLOAT:
        case VK_FORMAT_R16_UINT:
        case VK_FORMAT_R16_UNORM:
        case VK_FORMAT_R8G8_UNORM: return 2;
        case VK_FORMAT_R32_SFLOAT:
        case VK_FORMAT_R32_UINT:
        case VK_FORMAT_R16G16_SFLOAT:
        case VK_FORMAT_R8G8B8A8_UNORM:
        case VK_FORMAT_R8G8B8A8_SRGB:
        case VK_FORMAT_B8G8R8A8_UNORM:
        case VK_FORMAT_B8G8R8A8_SRGB:
        case VK_FORMAT_A2B10G10R10_UNORM_PACK32: return 4;
        case VK_FORMAT_R16G16B16A16_SFLOAT:
        case VK_FORMAT_R16G16B16A16_UNORM:
        case VK_FORMAT_R32G32_SFLOAT:
        case VK_FORMAT_R32G32_UINT: return 8;
        case VK_FORMAT_R32G32B32A32_SFLOAT:
        case VK_FORMAT_R32G32B32A32_UINT: return 16;
        default: return 0;
    }
}

namespace {

std::string extent_text(VkExtent3D e) {
    return std::to_string(e.width) + "x" + std::to_string(e.height) + "x" + std::to_string(e.depth);
}

VkImageViewType view_type(VkImageType type) {
    return type == VK_IMAGE_TYPE_3D ? VK_IMAGE_VIEW_TYPE_3D : VK_IMAGE_VIEW_TYPE_2D;
}

}  // namespace

Result<GpuImage> create_image(Context& context, VkImageType type, VkFormat format, VkExtent3D extent,
                              VkImageUsageFlags usage, const char* what) {
    const std::string name = std::string(what) + " (" + extent_text(extent) + ")";
    if (type != VK_IMAGE_TYPE_2D && type != VK_IMAGE_TYPE_3D)
        return Error{"cannot create the " + name + ": only 2D and 3D images are supported"};
    if (extent.width == 0 || extent.height == 0 || extent.depth == 0 || (type == VK_IMAGE_TYPE_2D && extent.depth != 1))
        return Error{"cannot create the " + name + ": invalid extent"};

    // Ask first: the device says whether it can do this format for this usage, and up to
    // what size; creating an unsupported image is undefined behaviour, not an error code.
    VkImageFormatProperties limits{};
    const VkResult supported = vkGetPhysicalDeviceImageFormatProperties(context.physical_device(), format, type,
                                                                        VK_IMAGE_TILING_OPTIMAL, usage, 0, &limits);
    if (supported == VK_ERROR_FORMAT_NOT_SUPPORTED)
        return Error{"cannot create the " + name + ": " + context.device_name() + " does not support format " +
                     std::to_string(format) + " for this use (usage " + std::to_string(usage) + ")"};
    if (auto s = vk_check(supported, "vkGetPhysicalDeviceImageFormatProperties (" + name + ")"); !s) return s.error();
    if (extent.width > limits.maxExtent.width || extent.height > limits.maxExtent.height ||
        extent.depth > limits.maxExtent.depth)
        return Error{"cannot create the " + name + ": larger than the device's maximum " +
                     extent_text(limits.maxExtent) + " for this format"};

    GpuImage image;
    image.format = format;
    image.extent = extent;
    VkImageCreateInfo info{};
    info.sType = VK_STRUCTURE_TYPE_IMAGE_CREATE_INFO;
    info.imageType = type;
    info.format = format;
    info.extent = extent;
    info.mipLevels = 1;
    info.arrayLayers = 1;
    info.samples = VK_SAMPLE_COUNT_1_BIT;
    info.tiling = VK_IMAGE_TILING_OPTIMAL;
    info.usage = usage;
    info.sharingMode = VK_SHARING_MODE_EXCLUSIVE;
    info.initialLayout = VK_IMAGE_LAYOUT_UNDEFINED;
    if (auto s = vk_check(vkCreateImage(context.device(), &info, context.allocator(), &image.image),
                          "vkCreateImage (" + name + ")");
        !s)
        return s.error();

    VkMemoryRequirements requirements;
    vkGetImageMemoryRequirements(context.device(), image.image, &requirements);
    auto memory = allocate_memory(context, requirements, VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT, 0, name.c_str());
    if (!memory) {
        destroy_image(context, image);
        return memory.error();
    }
    image.memory = *memory;
    image.bytes = requirements.size;
    if (auto s = vk_check(vkBindImageMemory(context.device(), image.image, image.memory, 0),
                          "vkBindImageMemory (" + name + ")");
        !s) {
        destroy_image(context, image);
        return s.error();
    }

    // Storage/sampled/attachment images need a view; transfer-only ones cannot have one
    // (a view needs one of the view-compatible usages).
    const VkImageUsageFlags view_usages = VK_IMAGE_USAGE_SAMPLED_BIT | VK_IMAGE_USAGE_STORAGE_BIT |
                                          VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT | VK_IMAGE_USAGE_INPUT_ATTACHMENT_BIT;
    if (usage & view_usages) {
        VkImageViewCreateInfo view{};
        view.sType = VK_STRUCTURE_TYPE_IMAGE_VIEW_CREATE_INFO;
        view.image = image.image;
        view.viewType = view_type(type);
        view.format = format;
        view.subresourceRange = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 1, 0, 1};
        if (auto s = vk_check(vkCreateImageView(context.device(), &view, context.allocator(), &image.view),
                              "vkCreateImageView (" + name + ")");
            !s) {
            image.view = VK_NULL_HANDLE;
            destroy_image(context, image);
            return s.error();
        }
    }
    return image;
}

void destroy_image(Context& context, GpuImage& image) {
    if (image.view) vkDestroyImageView(context.device(), image.view, context.allocator());
    if (image.image) vkDestroyImage(context.device(), image.image, context.allocator());
    if (image.memory) vkFreeMemory(context.device(), image.memory, context.allocator());
    image = GpuImage{};
}

void image_barrier(VkCommandBuffer cmd, VkImage image, const ImageUse& from, const ImageUse& to) {
    VkImageMemoryBarrier barrier{};
    barrier.sType = VK_STRUCTURE_TYPE_IMAGE_MEMORY_BARRIER;
    barrier.srcAccessMask = from.access;
    barrier.dstAccessMask = to.access;
    barrier.oldLayout = from.layout;
    barrier.newLayout = to.layout;
    barrier.srcQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED;
    barrier.dstQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED;
    barrier.image = image;
    barrier.subresourceRange = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 1, 0, 1};
    vkCmdPipelineBarrier(cmd, from.stage, to.stage, 0, 0, nullptr, 0, nullptr, 1, &barrier);
}

VkDeviceSize packed_size(const GpuImage& image) {
    return VkDeviceSize(image.extent.width) * image.extent.height * image.extent.depth * texel_bytes(image.format);
}

namespace {

VkBufferImageCopy whole_image(const GpuImage& image) {
    VkBufferImageCopy region{};
    region.bufferOffset = 0;
    region.bufferRowLength = 0;  // tightly packed
    region.bufferImageHeight = 0;
    region.imageSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1};
    region.imageOffset = {0, 0, 0};
    region.imageExtent = image.extent;
    return region;
}

}  // namespace

Result<void> upload_image_3d(Context& context, GpuImage& image, const void* texels, VkDeviceSize size) {
    if (texel_bytes(image.format) == 0)
        return Error{"upload_image_3d: unsupported image format " + std::to_string(image.format)};
    if (size != packed_size(image) || texels == nullptr)
        return Error{"upload_image_3d: got " + format_bytes(size) + " of texels for an image of " +
                     extent_text(image.extent) + " that needs " + format_bytes(packed_size(image))};
    auto staging =
        create_host_buffer(context, size, VK_BUFFER_USAGE_TRANSFER_SRC_BIT, "staging buffer for an image upload");
    if (!staging) return staging.error();
    std::memcpy(staging->mapped, texels, size);
    const VkBuffer src = staging->buffer.buffer;
    auto done = submit_and_wait(context, [&](VkCommandBuffer cmd) { record_image_upload(cmd, image, src, 0); });
    destroy_host_buffer(context, *staging);
    if (!done) return Error{"uploading an image: " + done.message()};
    return success();
}

void record_image_upload(VkCommandBuffer cmd, const GpuImage& image, VkBuffer src, VkDeviceSize offset) {
    image_barrier(cmd, image.image, kImageUndefined, kImageTransferDst);
    VkBufferImageCopy region = whole_image(image);
    region.bufferOffset = offset;
    vkCmdCopyBufferToImage(cmd, src, image.image, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, 1, &region);
    image_barrier(cmd, image.image, kImageTransferDst, kImageComputeSampled);
}

void record_image_copy(VkCommandBuffer cmd, const GpuImage& image, VkBuffer dst, VkDeviceSize offset) {
    VkBufferImageCopy region = whole_image(image);
    region.bufferOffset = offset;
    vkCmdCopyImageToBuffer(cmd, image.image, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, dst, 1, &region);
}

Result<void> read_image(Context& context, const GpuImage& image, VkImageLayout current,
                        std::vector<std::uint8_t>& out) {
    if (texel_bytes(image.format) == 0)
        return Error{"read_image: unsupported image format " + std::to_string(image.format)};
    if (current == VK_IMAGE_LAYOUT_UNDEFINED)
        return Error{"read_image: the image is in layout UNDEFINED, so it holds nothing to read"};
    const VkDeviceSize size = packed_size(image);
    auto staging = create_host_buffer(context, size, VK_BUFFER_USAGE_TRANSFER_DST_BIT, "read-back buffer for an image");
    if (!staging) return staging.error();
    const VkBuffer dst = staging->buffer.buffer;
    auto done = submit_and_wait(context, [&](VkCommandBuffer cmd) {
        // From whatever wrote the image before (compute shader, transfer) and back to it.
        const ImageUse before{current, VK_PIPELINE_STAGE_ALL_COMMANDS_BIT, VK_ACCESS_MEMORY_WRITE_BIT};
        const ImageUse after{current, VK_PIPELINE_STAGE_ALL_COMMANDS_BIT,
                             VK_ACCESS_MEMORY_READ_BIT | VK_ACCESS_MEMORY_WRITE_BIT};
        image_barrier(cmd, image.image, before, kImageTransferSrc);
        const VkBufferImageCopy region = whole_image(image);
        vkCmdCopyImageToBuffer(cmd, image.image, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, dst, 1, &region);
        image_barrier(cmd, image.image, kImageTransferSrc, after);
        buffer_barrier(cmd, dst, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_WRITE_BIT,
                       VK_PIPELINE_STAGE_HOST_BIT, VK_ACCESS_HOST_READ_BIT);
    });
    if (done) {
        const auto* bytes = static_cast<const std::uint8_t*>(staging->mapped);
        out.assign(bytes, bytes + size);
    }
    destroy_host_buffer(context, *staging);
    if (!done) return Error{"reading back an image: " + done.message()};
    return success();
}

Result<void> read_image_2d(Context& context, const GpuImage& image, VkImageLayout current,
                           std::vector<std::uint8_t>& out) {
    if (image.extent.depth != 1)
        return Error{"read_image_2d: the image is 3D (" + extent_text(image.extent) + "); use read_image"};
    return read_image(context, image, current, out);
}

}  // namespace vkadf
