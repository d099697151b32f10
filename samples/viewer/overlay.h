// The Dear ImGui overlay: ImGui's context with its GLFW and Vulkan backends, and the render pass
// that draws ImGui's triangles over the swapchain image once the traced frame is copied there.
// Plain struct and free functions, like swapchain.h; built only with Dear ImGui (VKADF_VIEWER_UI).
#pragma once

#include <cstdint>
#include <vector>

#include <vulkan/vulkan.h>

#include "swapchain.h"
#include "vkadf/gpu.h"
#include "vkadf/result.h"

struct GLFWwindow;

namespace viewer {

struct Overlay {
    VkRenderPass render_pass = VK_NULL_HANDLE;  // for the swapchain's format, which must not change
    VkFormat format = VK_FORMAT_UNDEFINED;
    VkDescriptorPool descriptors = VK_NULL_HANDLE;  // the font texture's set
    std::vector<VkImageView> views;                 // one per swapchain image
    std::vector<VkFramebuffer> framebuffers;
    bool imgui = false, glfw = false, vulkan = false;  // what destroy_overlay shuts down
};

// ImGui for `window`, drawing into `swapchain`'s images; uploads the font atlas with a command
// buffer of `pool` (and waits for it). GLFW's callbacks are chained: the viewer's own run
// after ImGui's. No .ini file is written.
vkadf::Result<void> create_overlay(vkadf::Context& context, GLFWwindow* window, const Swapchain& swapchain,
                                   VkCommandPool pool, Overlay& out);
// The views and framebuffers of a (re-created) swapchain; detach before destroying it.
vkadf::Result<void> attach_overlay(vkadf::Context& context, const Swapchain& swapchain, Overlay& overlay);
void detach_overlay(vkadf::Context& context, Overlay& overlay);
void destroy_overlay(vkadf::Context& context, Overlay& overlay);

// Starts an ImGui frame (the backends' and ImGui's NewFrame): the panel's widgets follow.
void begin_overlay_frame();
// Ends the ImGui frame and draws it over swapchain image `image`, which the caller left in
// COLOR_ATTACHMENT_OPTIMAL (colour-attachment writes after its copy) and takes back in that layout.
void record_overlay(VkCommandBuffer cmd, const Overlay& overlay, std::uint32_t image, VkExtent2D extent);

}  // namespace viewer
