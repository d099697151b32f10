#include "swapchain.h"

#include <algorithm>
#include <string>

#include "gpu/resources.h"

namespace viewer {

using vkadf::Error;
using vkadf::Result;
using vkadf::vk_check;

Result<void> create_swapchain(vkadf::Context& context, VkSurfaceKHR surface, VkExtent2D wanted, VkSwapchainKHR old,
                              bool attachment, Swapchain& out) {
    VkPhysicalDevice gpu = context.physical_device();
    VkSurfaceCapabilitiesKHR caps{};
    if (Result<void> s = vk_check(vkGetPhysicalDeviceSurfaceCapabilitiesKHR(gpu, surface, &caps),
                                  "vkGetPhysicalDeviceSurfaceCapabilitiesKHR");
        !s)
        return s;

    std::uint32_t count = 0;
    vkGetPhysicalDeviceSurfaceFormatsKHR(gpu, surface, &count, nullptr);
    std::vector<VkSurfaceFormatKHR> formats(count);
    vkGetPhysicalDeviceSurfaceFormatsKHR(gpu, surface, &count, formats.data());
    VkSurfaceFormatKHR chosen{VK_FORMAT_UNDEFINED, VK_COLOR_SPACE_SRGB_NONLINEAR_KHR};
    for (const VkSurfaceFormatKHR& f : formats)
        if ((f.format == VK_FORMAT_B8G8R8A8_UNORM || f.format == VK_FORMAT_R8G8B8A8_UNORM) &&
            f.colorSpace == VK_COLOR_SPACE_SRGB_NONLINEAR_KHR) {
            chosen = f;
            break;
        }
    if (chosen.format == VK_FORMAT_UNDEFINED)
        return Error{
            "the window surface offers no B8G8R8A8_UNORM or R8G8B8A8_UNORM format with sRGB colour "
            "space; the viewer needs one of them"};

    // FIFO is the one present mode every driver has (and it paces the loop to the display).
    const VkPresentModeKHR present_mode = VK_PRESENT_MODE_FIFO_KHR;

    VkExtent2D extent = caps.currentExtent;
    if (extent.width == 0xFFFFFFFFu) {  // the surface size follows the swapchain
        extent.width = std::clamp(wanted.width, caps.minImageExtent.width, caps.maxImageExtent.width);
        extent.height = std::clamp(wanted.height, caps.minImageExtent.height, caps.maxImageExtent.height);
    }
    std::uint32_t image_count = caps.minImageCount + 1;
    if (caps.maxImageCount > 0) image_count = std::min(image_count, caps.maxImageCount);

    if (!(caps.supportedUsageFlags & VK_IMAGE_USAGE_TRANSFER_DST_BIT))
        return Error{"the window surface does not allow TRANSFER_DST images; the viewer blits into them"};
    out.readable = (caps.supportedUsageFlags & VK_IMAGE_USAGE_TRANSFER_SRC_BIT) != 0;
    out.attachable = attachment && (caps.supportedUsageFlags & VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT) != 0;
    VkImageUsageFlags usage = VK_IMAGE_USAGE_TRANSFER_DST_BIT;
    if (out.readable) usage |= VK_IMAGE_USAGE_TRANSFER_SRC_BIT;
    if (out.attachable) usage |= VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT;

    VkSwapchainCreateInfoKHR info{};
    info.sType = VK_STRUCTURE_TYPE_SWAPCHAIN_CREATE_INFO_KHR;
    info.surface = surface;
    info.minImageCount = image_count;
    info.imageFormat = chosen.format;
    info.imageColorSpace = chosen.colorSpace;
    info.imageExtent = extent;
    info.imageArrayLayers = 1;
    info.imageUsage = usage;
    info.imageSharingMode = VK_SHARING_MODE_EXCLUSIVE;
    info.preTransform = caps.currentTransform;
    info.compositeAlpha =
        (caps.supportedCompositeAlpha & VK_COMPOSITE_ALPHA_OPAQUE_BIT_KHR)
            ? VK_COMPOSITE_ALPHA_OPAQUE_BIT_KHR
            : VkCompositeAlphaFlagBitsKHR(caps.supportedCompositeAlpha & -caps.supportedCompositeAlpha);
    info.presentMode = present_mode;
    info.clipped = VK_TRUE;
    info.oldSwapchain = old;
    VkDevice device = context.device();
    if (Result<void> s = vk_check(
            vkCreateSwapchainKHR(device, &info, context.allocator(), &out.handle),
            "vkCreateSwapchainKHR (" + std::to_string(extent.width) + "x" + std::to_string(extent.height) + ")");
        !s)
        return s;
    out.format = chosen.format;
    out.extent = extent;
    vkGetSwapchainImagesKHR(device, out.handle, &count, nullptr);
    out.images.resize(count);
    vkGetSwapchainImagesKHR(device, out.handle, &count, out.images.data());
    out.render_finished.assign(count, VK_NULL_HANDLE);
    for (VkSemaphore& semaphore : out.render_finished) {
        VkSemaphoreCreateInfo si{};
        si.sType = VK_STRUCTURE_TYPE_SEMAPHORE_CREATE_INFO;
        if (Result<void> s = vk_check(vkCreateSemaphore(device, &si, context.allocator(), &semaphore),
                                      "vkCreateSemaphore (render finished)");
            !s) {
            destroy_swapchain(context, out);
            return s;
        }
    }
    return vkadf::success();
}

void destroy_swapchain(vkadf::Context& context, Swapchain& swapchain) {
    for (VkSemaphore semaphore : swapchain.render_finished)
        if (semaphore) vkDestroySemaphore(context.device(), semaphore, context.allocator());
    if (swapchain.handle) vkDestroySwapchainKHR(context.device(), swapchain.handle, context.allocator());
    swapchain = Swapchain{};
}

}  // namespace viewer
