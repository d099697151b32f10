// The viewer's swapchain: creation (and re-creation on resize), nothing else. Plain struct
// and free functions, in the style of niagara's swapchain.cpp.
#pragma once

#include <cstdint>
#include <vector>

#include <vulkan/vulkan.h>

#include "vkadf/gpu.h"
#include "vkadf/result.h"

namespace viewer {

struct Swapchain {
    VkSwapchainKHR handle = VK_NULL_HANDLE;
    VkFormat format = VK_FORMAT_UNDEFINED;
    VkExtent2D extent{0, 0};
    std::vector<VkImage> images;
    // One per swapchain image, not per frame in flight: a semaphore handed to vkQueuePresentKHR
    // may be reused only once that image is acquired again.
    std::vector<VkSemaphore> render_finished;
    bool readable = false;    // TRANSFER_SRC usage: screenshots read what was presented
    bool attachable = false;  // COLOR_ATTACHMENT usage (asked for): the panel's render pass draws into it
};

// Creates `out` for `surface` at `wanted` (used when the surface leaves the size to us),
// replacing `old` (which the caller destroys afterwards); `attachment`: with colour-attachment
// usage too, where the surface allows it (Swapchain::attachable says). The format is an 8-bit UNORM one:
// the tracer writes sRGB-encoded values already, so an _SRGB swapchain would encode twice.
vkadf::Result<void> create_swapchain(vkadf::Context& context, VkSurfaceKHR surface, VkExtent2D wanted,
                                     VkSwapchainKHR old, bool attachment, Swapchain& out);
void destroy_swapchain(vkadf::Context& context, Swapchain& swapchain);

}  // namespace viewer
