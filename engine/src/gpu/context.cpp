// The Vulkan context: either vkadf's own instance/device/queue (tools, tests, viewer) or the
// host's, borrowed (engines embedding vkadf, like Dear ImGui's Vulkan backend). In both modes
// vkadf adds only a command pool, one command buffer and a fence for submit_and_wait, and
// destroys only what it created.
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <mutex>
#include <string>
#include <vector>

#include "gpu/context_internal.h"
#include "gpu/resources.h"
#include "vkadf/gpu.h"

namespace vkadf {

namespace {

constexpr const char* kValidationLayer = "VK_LAYER_KHRONOS_validation";
// A broken frame loop can emit a message per frame: keep counting, stop storing.
constexpr std::size_t kMaxStoredMessages = 1000;

VKAPI_ATTR VkBool32 VKAPI_CALL debug_callback(VkDebugUtilsMessageSeverityFlagBitsEXT severity,
                                              VkDebugUtilsMessageTypeFlagsEXT /*types*/,
                                              const VkDebugUtilsMessengerCallbackDataEXT* data, void* user) {
    // The messenger is created for warnings and errors only; check anyway, since the
    // instance-creation messenger (pNext of VkInstanceCreateInfo) shares this callback.
    if (!(severity & (VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT | VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT)))
        return VK_FALSE;
    auto* state = static_cast<Context::Internals*>(user);
    std::string text =
        (severity & VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT) ? "validation error: " : "validation warning: ";
    text += data && data->pMessage ? data->pMessage : "(no message)";
    std::function<void(const std::string&)> forward;
    {
        std::lock_guard<std::mutex> lock(state->mutex);
        ++state->message_count;
        if (state->messages.size() < kMaxStoredMessages) state->messages.push_back(text);
        forward = state->on_message;
    }
    if (forward) forward(text);  // outside the lock: the host's callback may take its time
    return VK_FALSE;             // never abort the call that triggered it
}

VkDebugUtilsMessengerCreateInfoEXT messenger_info(Context::Internals* state) {
    VkDebugUtilsMessengerCreateInfoEXT info{};
    info.sType = VK_STRUCTURE_TYPE_DEBUG_UTILS_MESSENGER_CREATE_INFO_EXT;
    info.messageSeverity =
        VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT | VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT;
    info.messageType = VK_DEBUG_UTILS_MESSAGE_TYPE_GENERAL_BIT_EXT | VK_DEBUG_UTILS_MESSAGE_TYPE_VALIDATION_BIT_EXT |
                       VK_DEBUG_UTILS_MESSAGE_TYPE_PERFORMANCE_BIT_EXT;
    info.pfnUserCallback = debug_callback;
    info.pUserData = state;
    return info;
}

std::string hex(std::uint32_t value) {
    char text[16];
    std::snprintf(text, sizeof text, "0x%x", value);
    return text;
}

std::string join(const std::vector<std::string>& items) {
    std::string out;
    for (const auto& item : items) out += (out.empty() ? "" : ", ") + item;
    return out;
}

bool has_layer(const char* name) {
    std::uint32_t count = 0;
    if (vkEnumerateInstanceLayerProperties(&count, nullptr) != VK_SUCCESS) return false;
    std::vector<VkLayerProperties> layers(count);
    if (vkEnumerateInstanceLayerProperties(&count, layers.data()) != VK_SUCCESS) return false;
    return std::any_of(layers.begin(), layers.end(),
                       [&](const VkLayerProperties& l) { return std::strcmp(l.layerName, name) == 0; });
}

// Names of the instance extensions of the loader and drivers, plus those of `layer` if given.
std::vector<std::string> instance_extensions(const char* layer) {
    std::vector<std::string> names;
    auto add = [&](const char* source) {
        std::uint32_t count = 0;
        if (vkEnumerateInstanceExtensionProperties(source, &count, nullptr) != VK_SUCCESS) return;
        std::vector<VkExtensionProperties> props(count);
        if (vkEnumerateInstanceExtensionProperties(source, &count, props.data()) != VK_SUCCESS) return;
        for (const auto& p : props) names.emplace_back(p.extensionName);
    };
    add(nullptr);
    if (layer) add(layer);
    return names;
}

std::vector<std::string> device_extensions(VkPhysicalDevice gpu) {
    std::uint32_t count = 0;
    std::vector<std::string> names;
    if (vkEnumerateDeviceExtensionProperties(gpu, nullptr, &count, nullptr) != VK_SUCCESS) return names;
    std::vector<VkExtensionProperties> props(count);
    if (vkEnumerateDeviceExtensionProperties(gpu, nullptr, &count, props.data()) != VK_SUCCESS) return names;
    for (const auto& p : props) names.emplace_back(p.extensionName);
    return names;
}

std::vector<VkQueueFamilyProperties> queue_families(VkPhysicalDevice gpu) {
    std::uint32_t count = 0;
    vkGetPhysicalDeviceQueueFamilyProperties(gpu, &count, nullptr);
    std::vector<VkQueueFamilyProperties> families(count);
    vkGetPhysicalDeviceQueueFamilyProperties(gpu, &count, families.data());
    return families;
}

// A compute queue family, preferring graphics+compute (the viewer presents from the same
// queue it traces on); -1 if there is none.
int pick_queue_family(VkPhysicalDevice gpu) {
    auto families = queue_families(gpu);
    int compute_only = -1;
    for (std::size_t i = 0; i < families.size(); ++i) {
        const VkQueueFlags flags = families[i].queueFlags;
        if (families[i].queueCount == 0 || !(flags & VK_QUEUE_COMPUTE_BIT)) continue;
        if (flags & VK_QUEUE_GRAPHICS_BIT) return static_cast<int>(i);
        if (compute_only < 0) compute_only = static_cast<int>(i);
    }
    return compute_only;
}

int type_rank(VkPhysicalDeviceType type) {
    switch (type) {
        case VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU: return 0;
        case VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU: return 1;
        case VK_PHYSICAL_DEVICE_TYPE_VIRTUAL_GPU: return 2;
        case VK_PHYSICAL_DEVICE_TYPE_CPU: return 3;  // lavapipe
        default: return 4;
    }
}

std::string version_text(std::uint32_t v) {
    return std::to_string(VK_API_VERSION_MAJOR(v)) + "." + std::to_string(VK_API_VERSION_MINOR(v)) + "." +
           std::to_string(VK_API_VERSION_PATCH(v));
}

struct PickedDevice {
    VkPhysicalDevice gpu = VK_NULL_HANDLE;
    std::uint32_t queue_family = 0;
};

// The device whose name contains `wanted` (empty: any), usable by vkadf (Vulkan 1.2, a
// compute queue, the requested extensions), best type first. The error lists every device
// and why it was passed over.
Result<PickedDevice> pick_device(VkInstance instance, const std::string& wanted,
                                 const std::vector<const char*>& extensions) {
    std::uint32_t count = 0;
    if (auto s = vk_check(vkEnumeratePhysicalDevices(instance, &count, nullptr), "vkEnumeratePhysicalDevices"); !s)
        return s.error();
    std::vector<VkPhysicalDevice> gpus(count);
    if (auto s = vk_check(vkEnumeratePhysicalDevices(instance, &count, gpus.data()), "vkEnumeratePhysicalDevices"); !s)
        return s.error();
    if (gpus.empty()) return Error{"no Vulkan device found: install mesa-vulkan-drivers (lavapipe) or a GPU driver"};

    PickedDevice best;
    int best_rank = 1 << 30;
    std::vector<std::string> passed_over;
    for (VkPhysicalDevice gpu : gpus) {
        VkPhysicalDeviceProperties props;
        vkGetPhysicalDeviceProperties(gpu, &props);
        const std::string name = props.deviceName;
        std::string why;
        const int family = pick_queue_family(gpu);
        if (!wanted.empty() && name.find(wanted) == std::string::npos) {
            why = "name does not contain '" + wanted + "'";
        } else if (props.apiVersion < VK_API_VERSION_1_2) {
            why = "Vulkan " + version_text(props.apiVersion) + " < 1.2";
        } else if (family < 0) {
            why = "no compute queue";
        } else {
            const auto available = device_extensions(gpu);
            std::vector<std::string> missing;
            for (const char* ext : extensions)
                if (std::find(available.begin(), available.end(), ext) == available.end()) missing.emplace_back(ext);
            if (!missing.empty()) why = "lacks " + join(missing);
        }
        if (!why.empty()) {
            passed_over.push_back("'" + name + "' (" + why + ")");
            continue;
        }
        const int rank = type_rank(props.deviceType);
        if (rank < best_rank) {
            best_rank = rank;
            best.gpu = gpu;
            best.queue_family = static_cast<std::uint32_t>(family);
        }
    }
    if (best.gpu == VK_NULL_HANDLE) {
        std::string what =
            wanted.empty() ? "no usable Vulkan device" : "no usable Vulkan device named like '" + wanted + "'";
        return Error{what + "; devices: " + join(passed_over) +
                     (wanted.empty() ? "" : " (device_name / VKADF_DEVICE pick by substring)")};
    }
    return best;
}

}  // namespace

Result<std::unique_ptr<Context>> Context::create(const ContextCreateInfo& info) {
    // Built up in place: on any failure the destructor frees whatever exists so far.
    std::unique_ptr<Context> ctx(new Context());
    Internals& internals = *ctx->internals_;
    internals.on_message = info.on_validation_message;
    ctx->allocator_ = info.allocator;
    ctx->pipeline_cache_ = info.pipeline_cache;

    const bool any_borrowed = info.instance || info.physical_device || info.device || info.queue;
    if (any_borrowed) {
        // ---- Borrowed mode: the host's handles; vkadf adds only a command pool and a fence.
        std::vector<std::string> missing;
        if (!info.instance) missing.emplace_back("instance");
        if (!info.physical_device) missing.emplace_back("physical_device");
        if (!info.device) missing.emplace_back("device");
        if (!info.queue) missing.emplace_back("queue");
        if (!missing.empty())
            return Error{
                "ContextCreateInfo: borrowing the host's Vulkan objects needs instance, "
                "physical_device, device and queue all set; missing: " +
                join(missing)};
        const auto families = queue_families(info.physical_device);
        if (info.queue_family >= families.size() || !(families[info.queue_family].queueFlags & VK_QUEUE_COMPUTE_BIT))
            return Error{"ContextCreateInfo: queue_family " + std::to_string(info.queue_family) +
                         " does not support compute (the tracer is a compute shader); pass a "
                         "queue from a family with VK_QUEUE_COMPUTE_BIT"};
        if (info.api_version < kRequiredVulkanVersion)
            return Error{"ContextCreateInfo: api_version is " +
                             (info.api_version ? "Vulkan " + version_text(info.api_version) : std::string("not set")) +
                             "; vkadf's shaders need an instance created with VkApplicationInfo::apiVersion "
                             ">= VK_API_VERSION_1_2: create the instance with 1.2 or later and pass that version",
                         ErrorKind::unsupported};
        VkPhysicalDeviceProperties device_properties;
        vkGetPhysicalDeviceProperties(info.physical_device, &device_properties);
        if (device_properties.apiVersion < kRequiredVulkanVersion)
            return Error{std::string("ContextCreateInfo: the device '") + device_properties.deviceName +
                             "' supports Vulkan " + version_text(device_properties.apiVersion) + "; vkadf needs 1.2",
                         ErrorKind::unsupported};
        ctx->write_without_format_ = info.write_without_format;
        ctx->instance_ = info.instance;
        ctx->physical_device_ = info.physical_device;
        ctx->device_ = info.device;
        ctx->queue_ = info.queue;
        ctx->queue_family_ = info.queue_family;
    } else {
        // ---- Own mode: instance (+ validation), physical device, device, queue.
        std::uint32_t loader_version = VK_API_VERSION_1_0;
        vkEnumerateInstanceVersion(&loader_version);
        if (loader_version < VK_API_VERSION_1_2)
            return Error{"the Vulkan loader supports only Vulkan " + version_text(loader_version) +
                         "; vkadf needs 1.2: update libvulkan1"};

        std::vector<const char*> layers;
        std::vector<const char*> extensions = info.instance_extensions;
        if (info.validation) {
            if (!has_layer(kValidationLayer))
                return Error{std::string("validation was requested but ") + kValidationLayer +
                             " is not installed: install vulkan-validationlayers (or turn "
                             "validation off)"};
            layers.push_back(kValidationLayer);
            extensions.push_back(VK_EXT_DEBUG_UTILS_EXTENSION_NAME);
            extensions.push_back(VK_EXT_VALIDATION_FEATURES_EXTENSION_NAME);
        }
        const auto available = instance_extensions(info.validation ? kValidationLayer : nullptr);
        std::vector<std::string> missing;
        for (const char* ext : extensions)
            if (std::find(available.begin(), available.end(), ext) == available.end()) missing.emplace_back(ext);
        if (!missing.empty())
            return Error{"Vulkan instance extensions not available: " + join(missing) +
                         (info.validation ? " (validation needs vulkan-validationlayers)" : "")};

        VkApplicationInfo app{};
        app.sType = VK_STRUCTURE_TYPE_APPLICATION_INFO;
        app.pApplicationName = "vkadf";
        app.pEngineName = "vkadf";
        app.apiVersion = kRequiredVulkanVersion;

        // Synchronization validation on, best practices off (it flags lavapipe-irrelevant
        // advice); the messenger in the chain also catches vkCreate/DestroyInstance messages.
        VkValidationFeatureEnableEXT enables[] = {VK_VALIDATION_FEATURE_ENABLE_SYNCHRONIZATION_VALIDATION_EXT};
        VkValidationFeaturesEXT features{};
        features.sType = VK_STRUCTURE_TYPE_VALIDATION_FEATURES_EXT;
        features.enabledValidationFeatureCount = 1;
        features.pEnabledValidationFeatures = enables;
        VkDebugUtilsMessengerCreateInfoEXT messenger = messenger_info(&internals);
        features.pNext = &messenger;

        VkInstanceCreateInfo ci{};
        ci.sType = VK_STRUCTURE_TYPE_INSTANCE_CREATE_INFO;
        ci.pNext = info.validation ? &features : nullptr;
        ci.pApplicationInfo = &app;
        ci.enabledLayerCount = static_cast<std::uint32_t>(layers.size());
        ci.ppEnabledLayerNames = layers.data();
        ci.enabledExtensionCount = static_cast<std::uint32_t>(extensions.size());
        ci.ppEnabledExtensionNames = extensions.data();
        const VkResult r = vkCreateInstance(&ci, ctx->allocator_, &ctx->instance_);
        if (r == VK_ERROR_INCOMPATIBLE_DRIVER)
            return Error{"no Vulkan driver found: install mesa-vulkan-drivers (lavapipe) or a GPU driver"};
        if (auto s = vk_check(r, "vkCreateInstance"); !s) {
            ctx->instance_ = VK_NULL_HANDLE;
            return s.error();
        }
        ctx->owns_instance_ = true;

        if (info.validation) {
            auto create_messenger = reinterpret_cast<PFN_vkCreateDebugUtilsMessengerEXT>(
                vkGetInstanceProcAddr(ctx->instance_, "vkCreateDebugUtilsMessengerEXT"));
            if (!create_messenger) return Error{"vkCreateDebugUtilsMessengerEXT is not available"};
            if (auto s = vk_check(create_messenger(ctx->instance_, &messenger, ctx->allocator_, &internals.messenger),
                                  "vkCreateDebugUtilsMessengerEXT");
                !s)
                return s.error();
        }

        std::string wanted = info.device_name;
        if (wanted.empty()) {
            if (const char* env = std::getenv("VKADF_DEVICE")) wanted = env;
        }
        auto picked = pick_device(ctx->instance_, wanted, info.device_extensions);
        if (!picked) return picked.error();
        ctx->physical_device_ = picked->gpu;
        ctx->queue_family_ = picked->queue_family;

        // Optional features the tracer can use; enabled only where supported.
        VkPhysicalDeviceFeatures supported{};
        vkGetPhysicalDeviceFeatures(ctx->physical_device_, &supported);
        VkPhysicalDeviceFeatures enabled{};
        enabled.shaderStorageImageWriteWithoutFormat = supported.shaderStorageImageWriteWithoutFormat;
        ctx->write_without_format_ = supported.shaderStorageImageWriteWithoutFormat == VK_TRUE;
        enabled.shaderInt16 = supported.shaderInt16;

        const float priority = 1.0f;
        VkDeviceQueueCreateInfo queue{};
        queue.sType = VK_STRUCTURE_TYPE_DEVICE_QUEUE_CREATE_INFO;
        queue.queueFamilyIndex = ctx->queue_family_;
        queue.queueCount = 1;
        queue.pQueuePriorities = &priority;
        VkDeviceCreateInfo dci{};
        dci.sType = VK_STRUCTURE_TYPE_DEVICE_CREATE_INFO;
        dci.queueCreateInfoCount = 1;
        dci.pQueueCreateInfos = &queue;
        dci.enabledExtensionCount = static_cast<std::uint32_t>(info.device_extensions.size());
        dci.ppEnabledExtensionNames = info.device_extensions.data();
        dci.pEnabledFeatures = &enabled;
        if (auto s =
                vk_check(vkCreateDevice(ctx->physical_device_, &dci, ctx->allocator_, &ctx->device_), "vkCreateDevice");
            !s) {
            ctx->device_ = VK_NULL_HANDLE;
            return s.error();
        }
        ctx->owns_device_ = true;
        vkGetDeviceQueue(ctx->device_, ctx->queue_family_, 0, &ctx->queue_);
    }

    vkGetPhysicalDeviceProperties(ctx->physical_device_, &ctx->properties_);
    // Vulkan 1.2 core (the version required above): whether fp16 denormals survive a conversion.
    VkPhysicalDeviceFloatControlsProperties float_controls{};
    float_controls.sType = VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_FLOAT_CONTROLS_PROPERTIES;
    VkPhysicalDeviceProperties2 properties2{};
    properties2.sType = VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_PROPERTIES_2;
    properties2.pNext = &float_controls;
    vkGetPhysicalDeviceProperties2(ctx->physical_device_, &properties2);
    internals.exact_halves = float_controls.shaderDenormPreserveFloat16 != VK_TRUE;
    ctx->timestamp_valid_bits_ = queue_families(ctx->physical_device_)[ctx->queue_family_].timestampValidBits;

    // ---- What vkadf owns in both modes: command pool + buffer and a fence.
    VkCommandPoolCreateInfo pool{};
    pool.sType = VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO;
    pool.flags = VK_COMMAND_POOL_CREATE_RESET_COMMAND_BUFFER_BIT;
    pool.queueFamilyIndex = ctx->queue_family_;
    if (auto s = vk_check(vkCreateCommandPool(ctx->device_, &pool, ctx->allocator_, &internals.command_pool),
                          "vkCreateCommandPool");
        !s) {
        internals.command_pool = VK_NULL_HANDLE;
        return s.error();
    }
    VkCommandBufferAllocateInfo cb{};
    cb.sType = VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO;
    cb.commandPool = internals.command_pool;
    cb.level = VK_COMMAND_BUFFER_LEVEL_PRIMARY;
    cb.commandBufferCount = 1;
    if (auto s = vk_check(vkAllocateCommandBuffers(ctx->device_, &cb, &internals.command_buffer),
                          "vkAllocateCommandBuffers");
        !s) {
        internals.command_buffer = VK_NULL_HANDLE;
        return s.error();
    }
    VkFenceCreateInfo fence{};
    fence.sType = VK_STRUCTURE_TYPE_FENCE_CREATE_INFO;
    if (auto s = vk_check(vkCreateFence(ctx->device_, &fence, ctx->allocator_, &internals.fence), "vkCreateFence");
        !s) {
        internals.fence = VK_NULL_HANDLE;
        return s.error();
    }
    return ctx;
}

Context::Context() : internals_(std::make_unique<Internals>()) {}

Context::~Context() {
    Internals& in = *internals_;
    if (device_) {
        // Our submits have all been waited for, but the host's (borrowed) or the viewer's
        // may still be running on resources we are about to free.
        if (owns_device_)
            vkDeviceWaitIdle(device_);
        else if (queue_)
            vkQueueWaitIdle(queue_);
        if (in.fence) vkDestroyFence(device_, in.fence, allocator_);
        if (in.command_pool) vkDestroyCommandPool(device_, in.command_pool, allocator_);  // + its buffer
        if (owns_device_) vkDestroyDevice(device_, allocator_);
    }
    if (in.messenger) {
        auto destroy = reinterpret_cast<PFN_vkDestroyDebugUtilsMessengerEXT>(
            vkGetInstanceProcAddr(instance_, "vkDestroyDebugUtilsMessengerEXT"));
        if (destroy) destroy(instance_, in.messenger, allocator_);
    }
    if (owns_instance_ && instance_) vkDestroyInstance(instance_, allocator_);
}

std::size_t Context::validation_message_count() const {
    std::lock_guard<std::mutex> lock(internals_->mutex);
    return internals_->message_count;
}

std::vector<std::string> Context::validation_messages() const {
    std::lock_guard<std::mutex> lock(internals_->mutex);
    return internals_->messages;
}

Result<void> submit_and_wait(Context& context, const std::function<void(VkCommandBuffer)>& record) {
    Context::Internals& in = context.internals();
    VkDevice device = context.device();
    VkCommandBuffer cmd = in.command_buffer;
    if (auto s = vk_check(vkResetCommandBuffer(cmd, 0), "vkResetCommandBuffer"); !s) return s;
    VkCommandBufferBeginInfo begin{};
    begin.sType = VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO;
    begin.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
    if (auto s = vk_check(vkBeginCommandBuffer(cmd, &begin), "vkBeginCommandBuffer"); !s) return s;
    record(cmd);
    if (auto s = vk_check(vkEndCommandBuffer(cmd), "vkEndCommandBuffer (recording the submit)"); !s) return s;
    VkSubmitInfo submit{};
    submit.sType = VK_STRUCTURE_TYPE_SUBMIT_INFO;
    submit.commandBufferCount = 1;
    submit.pCommandBuffers = &cmd;
    if (auto s = vk_check(vkQueueSubmit(context.queue(), 1, &submit, in.fence), "vkQueueSubmit"); !s) return s;
    // No timeout: a long offscreen frame on lavapipe can take seconds; a hang shows up as
    // VK_ERROR_DEVICE_LOST from the driver.
    const VkResult waited = vkWaitForFences(device, 1, &in.fence, VK_TRUE, UINT64_MAX);
    if (auto s = vk_check(waited, "vkWaitForFences (waiting for submitted work)"); !s) return s;
    if (auto s = vk_check(vkResetFences(device, 1, &in.fence), "vkResetFences"); !s) return s;
    // Reset now rather than at the next submit: frees what the recording held (lavapipe keeps
    // every recorded command in host memory) and drops references to the caller's objects.
    return vk_check(vkResetCommandBuffer(cmd, 0), "vkResetCommandBuffer");
}

Result<std::uint32_t> find_memory_type(const Context& context, std::uint32_t type_bits,
                                       VkMemoryPropertyFlags properties) {
    VkPhysicalDeviceMemoryProperties memory;
    vkGetPhysicalDeviceMemoryProperties(context.physical_device(), &memory);
    for (std::uint32_t i = 0; i < memory.memoryTypeCount; ++i)
        if ((type_bits & (1u << i)) && (memory.memoryTypes[i].propertyFlags & properties) == properties) return i;
    return Error{"no memory type with properties " + hex(properties) + " among types " + hex(type_bits) + " on " +
                     context.device_name(),
                 ErrorKind::unsupported};
}

double timestamp_ms(const Context& context, std::uint64_t from, std::uint64_t to) {
    const std::uint32_t bits = context.timestamp_valid_bits();
    const std::uint64_t mask = bits >= 64 ? ~0ull : ((1ull << bits) - 1);
    return double((to - from) & mask) * double(context.properties().limits.timestampPeriod) * 1e-6;
}

std::uint64_t next_upload_id(Context& context) { return ++context.internals().upload_counter; }

}  // namespace vkadf
