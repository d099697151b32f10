// Internal Vulkan helpers shared by the gpu/ and present/ code: buffers, images, barriers,
// uploads and read-backs. Plain structs (GpuBuffer, GpuImage from vkadf/gpu.h) and free
// functions, in the style of niagara's resources.cpp.
//
// Conventions, for every function here:
// - Every Vulkan call is checked; a failure comes back as an Error whose message names what
//   was being made (the `what` argument, e.g. "node buffer") and, for allocations, how big.
//   On failure nothing is left behind: whatever was created so far is destroyed again.
// - Every create/destroy uses context.allocator().
// - The destroy_* functions are idempotent: they accept null handles and reset the struct.
// - Functions that run GPU work (upload_*, read_*) use Context::submit_and_wait, so they
//   block until the work is done and, like submit_and_wait, must not be called from two
//   threads at once on the same context.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include <vulkan/vulkan.h>

#include "vkadf/gpu.h"

namespace vkadf {

// ---- Errors ---------------------------------------------------------------------------------

// "VK_ERROR_OUT_OF_DEVICE_MEMORY" etc.; "VkResult(N)" for codes it does not know.
const char* vk_result_name(VkResult result);
// success() for VK_SUCCESS, else Error{"<what> failed: <result name>"}. `what` names the call
// and its object, e.g. "vkCreateSampler (nearest sampler)".
Result<void> vk_check(VkResult result, const std::string& what);
// "1.5 MiB", "640 B": sizes in error messages.
std::string format_bytes(std::uint64_t bytes);

// ---- Buffers --------------------------------------------------------------------------------

// A buffer with its own memory of the given properties (e.g. DEVICE_LOCAL). size > 0.
Result<GpuBuffer> create_buffer(Context& context, VkDeviceSize size, VkBufferUsageFlags usage,
                                VkMemoryPropertyFlags properties, const char* what = "buffer");
// Also destroys the buffer's view, if it has one.
void destroy_buffer(Context& context, GpuBuffer& buffer);
// Gives `buffer` a view of all of it as texels of `format`, after checking that the device can
// read that format from a uniform texel buffer. The caller checks maxTexelBufferElements
// before it allocates (upload_adf does).
Result<void> create_texel_view(Context& context, GpuBuffer& buffer, VkFormat format, const char* what);

// A host-visible, host-coherent buffer that stays mapped for its whole life (host-cached
// memory preferred, for read-back): parameter data, staging, results read by the CPU.
// Writes through `mapped` need no flush; reading GPU results needs the GPU->host barrier
// (buffer_barrier(..., VK_PIPELINE_STAGE_HOST_BIT, VK_ACCESS_HOST_READ_BIT)) in the command
// buffer that wrote them, and the submit to have finished.
struct HostBuffer {
    GpuBuffer buffer;
    void* mapped = nullptr;
};
Result<HostBuffer> create_host_buffer(Context& context, VkDeviceSize size, VkBufferUsageFlags usage,
                                      const char* what = "host buffer");
void destroy_host_buffer(Context& context, HostBuffer& buffer);

// A device-local buffer holding `size` bytes from `data`, filled through a staging buffer.
// TRANSFER_DST is added to `usage`. When it returns, the copy has finished and a barrier
// has made it visible to compute-shader reads (VK_ACCESS_SHADER_READ_BIT) of later
// submissions on the context's queue.
Result<GpuBuffer> upload_buffer(Context& context, const void* data, VkDeviceSize size, VkBufferUsageFlags usage,
                                const char* what = "buffer");

// Copies a whole device buffer to `out` (resized). The buffer needs TRANSFER_SRC usage. Any
// earlier GPU write on the queue is waited for (the barrier's source is ALL_COMMANDS).
Result<void> read_buffer(Context& context, const GpuBuffer& buffer, std::vector<std::uint8_t>& out);

// A pipeline barrier for a whole buffer (memory dependency, no queue-family transfer).
void buffer_barrier(VkCommandBuffer cmd, VkBuffer buffer, VkPipelineStageFlags src_stage, VkAccessFlags src_access,
                    VkPipelineStageFlags dst_stage, VkAccessFlags dst_access);

// Writes a frame's small data into device buffers from the command buffer (vkCmdUpdateBuffer,
// in pieces of its 64 KiB limit), so that it is ordered with the frames on the queue: after an
// execution barrier COMPUTE_SHADER -> TRANSFER (a write after earlier dispatches' reads needs no
// more) and before a TRANSFER_WRITE -> COMPUTE_SHADER / SHADER_READ barrier on each buffer.
struct BufferUpdate {
    VkBuffer buffer = VK_NULL_HANDLE;
    const void* data = nullptr;
    std::size_t bytes = 0;
};
void record_buffer_updates(VkCommandBuffer cmd, std::span<const BufferUpdate> updates);

// ---- Images ---------------------------------------------------------------------------------

// Bytes of one texel of an uncompressed colour format; 0 for formats these helpers do not
// know (compressed, depth/stencil, multi-planar).
std::uint32_t texel_bytes(VkFormat format);

// A 2D or 3D colour image (one mip level, one layer, optimal tiling, layout UNDEFINED) with
// its own memory and a view of the same type. Checks first that the device supports the
// format for `usage` at this extent, so an unsupported format is a clear error, not a crash.
Result<GpuImage> create_image(Context& context, VkImageType type, VkFormat format, VkExtent3D extent,
                              VkImageUsageFlags usage, const char* what = "image");
void destroy_image(Context& context, GpuImage& image);

// Where an image is and what last touched it (or will touch it next).
struct ImageUse {
    VkImageLayout layout;
    VkPipelineStageFlags stage;
    VkAccessFlags access;
};
// Records a barrier (vkCmdPipelineBarrier) for the whole image (colour aspect): waits for
// from.stage/from.access, transitions from.layout -> to.layout, makes it visible to
// to.stage/to.access. from.layout UNDEFINED discards the contents.
void image_barrier(VkCommandBuffer cmd, VkImage image, const ImageUse& from, const ImageUse& to);

// Some common uses, for image_barrier.
inline constexpr ImageUse kImageUndefined{VK_IMAGE_LAYOUT_UNDEFINED, VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT, 0};
inline constexpr ImageUse kImageTransferDst{VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, VK_PIPELINE_STAGE_TRANSFER_BIT,
                                            VK_ACCESS_TRANSFER_WRITE_BIT};
inline constexpr ImageUse kImageTransferSrc{VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, VK_PIPELINE_STAGE_TRANSFER_BIT,
                                            VK_ACCESS_TRANSFER_READ_BIT};
inline constexpr ImageUse kImageComputeSampled{VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL,
                                               VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_ACCESS_SHADER_READ_BIT};
inline constexpr ImageUse kImageComputeStorageWrite{VK_IMAGE_LAYOUT_GENERAL, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT,
                                                    VK_ACCESS_SHADER_WRITE_BIT};

// Fills a whole image (2D or 3D; the name says what ADFs use) with tightly packed texels,
// row by row, slice by slice; size must be extent * texel_bytes(format). The image needs
// TRANSFER_DST and SAMPLED usage; its old contents are discarded. When it returns the image is in
// SHADER_READ_ONLY_OPTIMAL and visible to compute-shader reads of later submissions.
Result<void> upload_image_3d(Context& context, GpuImage& image, const void* texels, VkDeviceSize size);

// Records the same upload from `src` at `offset` (tightly packed texels) into cmd, with the
// barriers: from UNDEFINED to TRANSFER_DST, then to SHADER_READ_ONLY_OPTIMAL, visible to
// compute-shader reads later in the queue.
void record_image_upload(VkCommandBuffer cmd, const GpuImage& image, VkBuffer src, VkDeviceSize offset);

// Copies a whole image (2D or 3D) to `out`, tightly packed as upload_image_3d takes it. The
// image needs TRANSFER_SRC usage and must be in `current` (not UNDEFINED); it is back in
// `current` afterwards. Earlier GPU writes on the queue are waited for.
Result<void> read_image(Context& context, const GpuImage& image, VkImageLayout current, std::vector<std::uint8_t>& out);
// Bytes of a whole image, tightly packed.
VkDeviceSize packed_size(const GpuImage& image);
// Records the copy of a whole image in layout TRANSFER_SRC_OPTIMAL into `dst` at `offset`,
// tightly packed, without a barrier: the caller orders it after the image's writes (transfer
// read) and before the host's read of `dst`.
void record_image_copy(VkCommandBuffer cmd, const GpuImage& image, VkBuffer dst, VkDeviceSize offset);
// The same, for 2D images only (offscreen frames): refuses a 3D image.
Result<void> read_image_2d(Context& context, const GpuImage& image, VkImageLayout current,
                           std::vector<std::uint8_t>& out);

}  // namespace vkadf
