#include "overlay.h"

#include <algorithm>
#include <array>
#include <cstdio>
#include <string>

#define GLFW_INCLUDE_VULKAN
#include <GLFW/glfw3.h>
#include <imgui.h>
#include <backends/imgui_impl_glfw.h>
#include <backends/imgui_impl_vulkan.h>

#include "gpu/resources.h"

namespace viewer {

using vkadf::Error;
using vkadf::Result;
using vkadf::vk_check;

namespace {

// ImGui's backend reports its Vulkan errors through a plain function pointer; the first is kept
// for create_overlay to return (later ones, while drawing, go to stderr).
VkResult g_backend_error = VK_SUCCESS;
void on_backend_result(VkResult result) {
    if (result == VK_SUCCESS) return;
    if (g_backend_error == VK_SUCCESS) g_backend_error = result;
    std::fprintf(stderr, "vkadf-viewer: Dear ImGui's Vulkan backend: VkResult %d\n", int(result));
}

// LOAD keeps the traced frame under the panel; the explicit barriers around the pass (the
// caller's) move the image in and out of COLOR_ATTACHMENT_OPTIMAL, so the pass changes no layout.
Result<VkRenderPass> create_render_pass(vkadf::Context& context, VkFormat format) {
    VkAttachmentDescription colour{};
    colour.format = format;
    colour.samples = VK_SAMPLE_COUNT_1_BIT;
    colour.loadOp = VK_ATTACHMENT_LOAD_OP_LOAD;
    colour.storeOp = VK_ATTACHMENT_STORE_OP_STORE;
    colour.stencilLoadOp = VK_ATTACHMENT_LOAD_OP_DONT_CARE;
    colour.stencilStoreOp = VK_ATTACHMENT_STORE_OP_DONT_CARE;
    colour.initialLayout = VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL;
    colour.finalLayout = VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL;
    VkAttachmentReference reference{0, VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL};
    VkSubpassDescription subpass{};
    subpass.pipelineBindPoint = VK_PIPELINE_BIND_POINT_GRAPHICS;
    subpass.colorAttachmentCount = 1;
    subpass.pColorAttachments = &reference;
    // Both ends are the caller's pipeline barriers; these only state the colour-output stage.
    std::array<VkSubpassDependency, 2> dependencies{};
    dependencies[0].srcSubpass = VK_SUBPASS_EXTERNAL;
    dependencies[0].dstSubpass = 0;
    dependencies[0].srcStageMask = VK_PIPELINE_STAGE_COLOR_ATTACHMENT_OUTPUT_BIT;
    dependencies[0].dstStageMask = VK_PIPELINE_STAGE_COLOR_ATTACHMENT_OUTPUT_BIT;
    dependencies[0].srcAccessMask = VK_ACCESS_COLOR_ATTACHMENT_WRITE_BIT;
    dependencies[0].dstAccessMask = VK_ACCESS_COLOR_ATTACHMENT_READ_BIT | VK_ACCESS_COLOR_ATTACHMENT_WRITE_BIT;
    dependencies[1].srcSubpass = 0;
    dependencies[1].dstSubpass = VK_SUBPASS_EXTERNAL;
    dependencies[1].srcStageMask = VK_PIPELINE_STAGE_COLOR_ATTACHMENT_OUTPUT_BIT;
    dependencies[1].dstStageMask = VK_PIPELINE_STAGE_COLOR_ATTACHMENT_OUTPUT_BIT;
    dependencies[1].srcAccessMask = VK_ACCESS_COLOR_ATTACHMENT_WRITE_BIT;
    dependencies[1].dstAccessMask = VK_ACCESS_COLOR_ATTACHMENT_READ_BIT | VK_ACCESS_COLOR_ATTACHMENT_WRITE_BIT;
    VkRenderPassCreateInfo info{};
    info.sType = VK_STRUCTURE_TYPE_RENDER_PASS_CREATE_INFO;
    info.attachmentCount = 1;
    info.pAttachments = &colour;
    info.subpassCount = 1;
    info.pSubpasses = &subpass;
    info.dependencyCount = std::uint32_t(dependencies.size());
    info.pDependencies = dependencies.data();
    VkRenderPass pass = VK_NULL_HANDLE;
    if (Result<void> s = vk_check(vkCreateRenderPass(context.device(), &info, context.allocator(), &pass),
                                  "vkCreateRenderPass (panel)");
        !s)
        return s.error();
    return pass;
}

Result<void> upload_fonts(vkadf::Context& context, VkCommandPool pool) {
    VkDevice device = context.device();
    VkCommandBufferAllocateInfo alloc{};
    alloc.sType = VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO;
    alloc.commandPool = pool;
    alloc.level = VK_COMMAND_BUFFER_LEVEL_PRIMARY;
    alloc.commandBufferCount = 1;
    VkCommandBuffer cmd = VK_NULL_HANDLE;
    if (Result<void> s = vk_check(vkAllocateCommandBuffers(device, &alloc, &cmd), "vkAllocateCommandBuffers (fonts)");
        !s)
        return s;
    VkCommandBufferBeginInfo begin{};
    begin.sType = VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO;
    begin.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
    vkBeginCommandBuffer(cmd, &begin);
    const bool recorded = ImGui_ImplVulkan_CreateFontsTexture(cmd);
    vkEndCommandBuffer(cmd);
    VkSubmitInfo submit{};
    submit.sType = VK_STRUCTURE_TYPE_SUBMIT_INFO;
    submit.commandBufferCount = 1;
    submit.pCommandBuffers = &cmd;
    Result<void> s = recorded ? vk_check(vkQueueSubmit(context.queue(), 1, &submit, VK_NULL_HANDLE), "vkQueueSubmit")
                              : Result<void>(Error{"Dear ImGui could not record its font upload"});
    vkDeviceWaitIdle(device);  // once, at start: the staging buffer goes right after
    vkFreeCommandBuffers(device, pool, 1, &cmd);
    ImGui_ImplVulkan_DestroyFontUploadObjects();
    return s;
}

}  // namespace

Result<void> create_overlay(vkadf::Context& context, GLFWwindow* window, const Swapchain& swapchain, VkCommandPool pool,
                            Overlay& out) {
    IMGUI_CHECKVERSION();
    ImGui::CreateContext();
    out.imgui = true;
    ImGui::GetIO().IniFilename = nullptr;  // the panel's place is fixed; nothing to remember
    ImGui::StyleColorsDark();
    if (!ImGui_ImplGlfw_InitForVulkan(window, true)) return Error{"Dear ImGui's GLFW backend did not start"};
    out.glfw = true;

    // One combined image sampler: the font atlas, the only texture the panel has.
    VkDescriptorPoolSize size{VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER, 1};
    VkDescriptorPoolCreateInfo pi{};
    pi.sType = VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO;
    pi.flags = VK_DESCRIPTOR_POOL_CREATE_FREE_DESCRIPTOR_SET_BIT;
    pi.maxSets = 1;
    pi.poolSizeCount = 1;
    pi.pPoolSizes = &size;
    if (Result<void> s = vk_check(vkCreateDescriptorPool(context.device(), &pi, context.allocator(), &out.descriptors),
                                  "vkCreateDescriptorPool (panel)");
        !s)
        return s;
    auto pass = create_render_pass(context, swapchain.format);
    if (!pass) return pass.error();
    out.render_pass = pass.value();
    out.format = swapchain.format;

    ImGui_ImplVulkan_InitInfo info{};
    info.Instance = context.instance();
    info.PhysicalDevice = context.physical_device();
    info.Device = context.device();
    info.QueueFamily = context.queue_family();
    info.Queue = context.queue();
    info.DescriptorPool = out.descriptors;
    info.Subpass = 0;
    // The backend keeps one vertex/index buffer pair per "image" and rewrites the oldest each
    // frame: as many as swapchain images is more than the viewer's two frames in flight.
    info.MinImageCount = 2;
    info.ImageCount = std::max<std::uint32_t>(2, std::uint32_t(swapchain.images.size()));
    info.MSAASamples = VK_SAMPLE_COUNT_1_BIT;
    info.Allocator = context.allocator();
    info.CheckVkResultFn = on_backend_result;
    g_backend_error = VK_SUCCESS;
    if (!ImGui_ImplVulkan_Init(&info, out.render_pass)) return Error{"Dear ImGui's Vulkan backend did not start"};
    out.vulkan = true;
    if (Result<void> s = upload_fonts(context, pool); !s) return s;
    if (g_backend_error != VK_SUCCESS)
        return Error{"Dear ImGui's Vulkan backend failed: VkResult " + std::to_string(int(g_backend_error))};
    return attach_overlay(context, swapchain, out);
}

Result<void> attach_overlay(vkadf::Context& context, const Swapchain& swapchain, Overlay& overlay) {
    detach_overlay(context, overlay);
    if (swapchain.format != overlay.format)
        return Error{"the re-created swapchain has another format than the panel's render pass"};
    VkDevice device = context.device();
    for (VkImage image : swapchain.images) {
        VkImageViewCreateInfo vi{};
        vi.sType = VK_STRUCTURE_TYPE_IMAGE_VIEW_CREATE_INFO;
        vi.image = image;
        vi.viewType = VK_IMAGE_VIEW_TYPE_2D;
        vi.format = swapchain.format;
        vi.subresourceRange = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 1, 0, 1};
        VkImageView view = VK_NULL_HANDLE;
        if (Result<void> s =
                vk_check(vkCreateImageView(device, &vi, context.allocator(), &view), "vkCreateImageView (panel)");
            !s)
            return s;
        overlay.views.push_back(view);
        VkFramebufferCreateInfo fi{};
        fi.sType = VK_STRUCTURE_TYPE_FRAMEBUFFER_CREATE_INFO;
        fi.renderPass = overlay.render_pass;
        fi.attachmentCount = 1;
        fi.pAttachments = &view;
        fi.width = swapchain.extent.width;
        fi.height = swapchain.extent.height;
        fi.layers = 1;
        VkFramebuffer framebuffer = VK_NULL_HANDLE;
        if (Result<void> s = vk_check(vkCreateFramebuffer(device, &fi, context.allocator(), &framebuffer),
                                      "vkCreateFramebuffer (panel)");
            !s)
            return s;
        overlay.framebuffers.push_back(framebuffer);
    }
    return vkadf::success();
}

void detach_overlay(vkadf::Context& context, Overlay& overlay) {
    for (VkFramebuffer f : overlay.framebuffers) vkDestroyFramebuffer(context.device(), f, context.allocator());
    for (VkImageView v : overlay.views) vkDestroyImageView(context.device(), v, context.allocator());
    overlay.framebuffers.clear();
    overlay.views.clear();
}

void destroy_overlay(vkadf::Context& context, Overlay& overlay) {
    detach_overlay(context, overlay);
    if (overlay.vulkan) ImGui_ImplVulkan_Shutdown();
    if (overlay.glfw) ImGui_ImplGlfw_Shutdown();
    if (overlay.imgui) ImGui::DestroyContext();
    if (overlay.render_pass) vkDestroyRenderPass(context.device(), overlay.render_pass, context.allocator());
    if (overlay.descriptors) vkDestroyDescriptorPool(context.device(), overlay.descriptors, context.allocator());
    overlay = Overlay{};
}

void begin_overlay_frame() {
    ImGui_ImplVulkan_NewFrame();
    ImGui_ImplGlfw_NewFrame();
    ImGui::NewFrame();
}

void record_overlay(VkCommandBuffer cmd, const Overlay& overlay, std::uint32_t image, VkExtent2D extent) {
    ImGui::Render();
    VkRenderPassBeginInfo begin{};
    begin.sType = VK_STRUCTURE_TYPE_RENDER_PASS_BEGIN_INFO;
    begin.renderPass = overlay.render_pass;
    begin.framebuffer = overlay.framebuffers.at(image);
    begin.renderArea = {{0, 0}, extent};
    vkCmdBeginRenderPass(cmd, &begin, VK_SUBPASS_CONTENTS_INLINE);
    ImGui_ImplVulkan_RenderDrawData(ImGui::GetDrawData(), cmd);
    vkCmdEndRenderPass(cmd);
}

}  // namespace viewer
