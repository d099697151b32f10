// What a Context keeps for vkadf's own use, behind the public struct: the command pool, buffer
// and fence of its blocking submits, the validation messenger and the message log. Engine code
// reaches them through these functions only.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <mutex>
#include <string>
#include <vector>

#include <vulkan/vulkan.h>

#include "vkadf/gpu.h"

namespace vkadf {

// The debug messenger calls in from the driver's and the layer's threads, hence the mutex.
struct Context::Internals {
    mutable std::mutex mutex;
    std::size_t message_count = 0;
    std::vector<std::string> messages;  // the first kMaxStoredMessages of them
    std::function<void(const std::string&)> on_message;
    VkDebugUtilsMessengerEXT messenger = VK_NULL_HANDLE;
    VkCommandPool command_pool = VK_NULL_HANDLE;
    VkCommandBuffer command_buffer = VK_NULL_HANDLE;  // from command_pool, freed with it
    VkFence fence = VK_NULL_HANDLE;
    std::uint64_t upload_counter = 0;
    // Halves decoded with integer operations (shaders/numerics.glsl: SPEC_EXACT_HALVES): where
    // the device does not report shaderDenormPreserveFloat16, so fp16 denormals may be flushed.
    // Read when a pipeline is made; tests may set it before creating the tracer.
    bool exact_halves = true;

    // Tracer::record splits the traced tiles into dispatches of at most this many ray steps
    // (workgroups x 64 rays x max steps), so that a huge image with many steps makes no dispatch
    // long enough for a GPU watchdog (Windows' TDR: 2 s); tests lower it.
    std::uint64_t max_dispatch_ray_steps = std::uint64_t(1) << 30;

    // The device limits vkadf checks against (properties().limits), writable for tests that
    // lower one to reach the path a smaller device takes.
    static VkPhysicalDeviceLimits& limits(Context& context) { return context.properties_.limits; }
};

// Records work with `record` into the context's one-time command buffer, submits it to the
// queue and waits for it (a fence). For uploads, read-backs and offscreen frames; one thread at
// a time per context.
Result<void> submit_and_wait(Context& context, const std::function<void(VkCommandBuffer)>& record);
// A memory type with the bits in `type_bits` and all of `properties`.
Result<std::uint32_t> find_memory_type(const Context& context, std::uint32_t type_bits,
                                       VkMemoryPropertyFlags properties);
// A number never returned before by this context (identifies uploads).
std::uint64_t next_upload_id(Context& context);
// Milliseconds between two timestamps the context's queue wrote, modulo the valid bits of its
// timestamps (they may wrap), for the renderer's and the benchmarks' GPU timings.
double timestamp_ms(const Context& context, std::uint64_t from, std::uint64_t to);

}  // namespace vkadf
