// vkadf-embed: how an engine embeds vkadf. The host owns its Vulkan set-up (raw Vulkan:
// instance, validation messenger, device, queue, command pool, images, render pass,
// pipelines) and lends its device to a vkadf Context. One command buffer then
//   1. traces every ADF instance (Tracer::record, with its own model matrix) into the host's
//      colour + hw_depth storage images, using the SAME view/projection as the raster pass;
//   2. lights the host's own geometry with the ADFs' soft shadows and contact occlusion
//      (HostLighting::record, from a depth pre-pass of the ground plane and an orange box);
//   3. rasterizes the plane and the box into a colour + D32 depth attachment, multiplying
//      those factors into their light;
//   4. depth-composites each traced image over it (a full-screen pass that writes
//      gl_FragDepth = hw_depth with a LESS test), so occlusion is right both ways.
// The result is read back and written as a PNG. --probe prints, as JSON, how many pixels
// show each kind of occlusion (worked out on the CPU from the traced depth and an analytic
// ray cast of the box and plane) and whether the composite got every one of them right.
//
// usage: vkadf-embed [--validation] [--size WxH] [--max-level N] [--probe] [--no-host-lighting] -o OUT.png
//                    [IN.adf|MESH.glb ...]
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <glm/glm.hpp>
#include <glm/gtc/matrix_transform.hpp>
#include <vulkan/vulkan.h>

#include "common/options.h"
#include "vkadf/adf.h"
#include "vkadf/build.h"
#include "vkadf/distance.h"
#include "vkadf/gpu.h"
#include "vkadf/image.h"
#include "vkadf/mesh.h"
#include "vkadf/host_lighting.h"
#include "vkadf/tracer.h"

// The host's SPIR-V, compiled at build time (samples/embed/CMakeLists.txt); the headers
// need <cstdint>, included above.
#include "composite_frag.h"
#include "composite_vert.h"
#include "raster_frag.h"
#include "raster_vert.h"

using vkadf::Error;
using vkadf::Result;

#define TRY(expr)                                     \
    do {                                              \
        auto try_status_ = (expr);                    \
        if (!try_status_) return try_status_.error(); \
    } while (0)

namespace {

Result<void> vk(VkResult result, const char* what) {
    if (result == VK_SUCCESS) return vkadf::success();
    return Error{std::string(what) + " failed (VkResult " + std::to_string(int(result)) + ")"};
}

// ---- Command line ------------------------------------------------------------------------

struct Options {
    bool validation = false;
    bool probe = false;
    bool host_lighting = true;
    glm::ivec2 size{640, 480};
    vkadf::options::MeshBuild build;  // for the meshes built here
    std::string out;
    std::vector<std::string> inputs;
};

// Reads the command line into `o`; returns the exit status when there is nothing to run.
std::optional<int> parse(int argc, char** argv, Options& o) {
    namespace options = vkadf::options;
    CLI::App app;
    options::describe(app,
                      "vkadf-embed [--validation] [--size WxH] [--max-level N] [--probe] -o OUT.png "
                      "[IN.adf|MESH.glb ...]",
                      "Renders a ground plane and a box with the host's own raster pipeline and the ADFs\n"
                      "(default: samples/bunny.glb built at level 7, placed twice) with vkadf's tracer in the\n"
                      "same command buffer, depth-composited, into OUT.png.");
    app.option_defaults()->multi_option_policy(CLI::MultiOptionPolicy::TakeLast);
    // Checked before any Vulkan set-up.
    app.add_option("inputs", o.inputs, "IN.adf files and meshes (.glb or .gltf), one instance each")
        ->check(CLI::ExistingFile.description(""));
    app.add_option("-o", o.out, "the composite picture")->type_name("OUT.png")->required();
    options::add_validation_flag(app, o.validation, false);
    options::add_size_option(app, o.size, 8);
    app.add_flag("--probe", o.probe,
                 "print JSON: pixels of each kind of occlusion, a probe pixel of each and\n"
                 "its colour, pixels the composite got wrong, validation messages");
    app.add_flag("!--no-host-lighting", o.host_lighting,
                 "leave the host's plane and box without the ADFs' shadows and occlusion");
    o.build.params.max_level = 7;  // the sample's default: a quicker build than the library's
    options::add_build_options(app, o.build, "Build options, for the meshes built here");
    if (std::optional<int> status = options::parse(app, argc, argv, "vkadf-embed", 2)) return status;
    if (o.inputs.empty()) o.inputs.push_back(VKADF_SOURCE_DIR "/samples/bunny.glb");
    return std::nullopt;
}

// An .adf file is loaded; anything else is read as glTF and built here.
vkadf::Result<vkadf::Adf> load_or_build(const std::string& path, const vkadf::options::MeshBuild& build) {
    if (!std::filesystem::exists(path)) return Error{"the file does not exist"};
    if (std::filesystem::path(path).extension() == ".adf") return vkadf::load_adf(path);
    auto mesh = vkadf::load_gltf(path);
    if (!mesh) return mesh.error();
    auto oracle = vkadf::DistanceOracle::create(*mesh, build.sign);
    if (!oracle) return oracle.error();
    return vkadf::build_adf(**oracle, build.params);
}

// ---- The host's Vulkan: nothing here is vkadf's ---------------------------------------------

struct Buffer {
    VkBuffer buffer = VK_NULL_HANDLE;
    VkDeviceMemory memory = VK_NULL_HANDLE;
    void* mapped = nullptr;  // host-visible and coherent: a sample's read-back and vertices
};
struct Image {
    VkImage image = VK_NULL_HANDLE;
    VkDeviceMemory memory = VK_NULL_HANDLE;
    VkImageView view = VK_NULL_HANDLE;
};

struct Host {
    VkInstance instance = VK_NULL_HANDLE;
    VkDebugUtilsMessengerEXT messenger = VK_NULL_HANDLE;
    VkPhysicalDevice gpu = VK_NULL_HANDLE;
    VkDevice device = VK_NULL_HANDLE;
    std::uint32_t family = 0;
    VkQueue queue = VK_NULL_HANDLE;
    bool write_without_format = false;  // shaderStorageImageWriteWithoutFormat enabled
    VkCommandPool pool = VK_NULL_HANDLE;
    std::vector<std::string> messages;  // validation warnings and errors

    static VKAPI_ATTR VkBool32 VKAPI_CALL on_message(VkDebugUtilsMessageSeverityFlagBitsEXT severity,
                                                     VkDebugUtilsMessageTypeFlagsEXT,
                                                     const VkDebugUtilsMessengerCallbackDataEXT* data, void* user) {
        if (severity >= VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT) {
            std::fprintf(stderr, "validation: %s\n", data->pMessage);
            static_cast<Host*>(user)->messages.push_back(data->pMessage);
        }
        return VK_FALSE;
    }

    Result<void> create(bool validation);
    // Device-level objects first, then (after the caller has destroyed its own) the device,
    // then the messenger and instance: messages about leaks arrive at vkDestroyDevice.
    void destroy();
    vkadf::Result<std::uint32_t> memory_type(std::uint32_t bits, VkMemoryPropertyFlags wanted) const;
};

Result<void> Host::create(bool validation) {
    VkApplicationInfo app{};
    app.sType = VK_STRUCTURE_TYPE_APPLICATION_INFO;
    app.pApplicationName = "vkadf-embed";
    app.apiVersion = VK_API_VERSION_1_2;  // vkadf needs Vulkan 1.2

    std::vector<const char*> layers, extensions;
    VkDebugUtilsMessengerCreateInfoEXT mci{};
    mci.sType = VK_STRUCTURE_TYPE_DEBUG_UTILS_MESSENGER_CREATE_INFO_EXT;
    mci.messageSeverity =
        VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT | VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT;
    mci.messageType = VK_DEBUG_UTILS_MESSAGE_TYPE_GENERAL_BIT_EXT | VK_DEBUG_UTILS_MESSAGE_TYPE_VALIDATION_BIT_EXT |
                      VK_DEBUG_UTILS_MESSAGE_TYPE_PERFORMANCE_BIT_EXT;
    mci.pfnUserCallback = on_message;
    mci.pUserData = this;
    const VkValidationFeatureEnableEXT sync = VK_VALIDATION_FEATURE_ENABLE_SYNCHRONIZATION_VALIDATION_EXT;
    VkValidationFeaturesEXT features{};
    features.sType = VK_STRUCTURE_TYPE_VALIDATION_FEATURES_EXT;
    features.pNext = &mci;  // also reports on vkCreateInstance / vkDestroyInstance themselves
    features.enabledValidationFeatureCount = 1;
    features.pEnabledValidationFeatures = &sync;
    if (validation) {
        std::uint32_t count = 0;
        vkEnumerateInstanceLayerProperties(&count, nullptr);
        std::vector<VkLayerProperties> available(count);
        vkEnumerateInstanceLayerProperties(&count, available.data());
        const bool found = std::any_of(available.begin(), available.end(), [](const VkLayerProperties& l) {
            return std::strcmp(l.layerName, "VK_LAYER_KHRONOS_validation") == 0;
        });
        if (!found)
            return Error{
                "--validation: VK_LAYER_KHRONOS_validation is not installed "
                "(install vulkan-validationlayers, or run without --validation)"};
        layers.push_back("VK_LAYER_KHRONOS_validation");
        extensions.push_back(VK_EXT_DEBUG_UTILS_EXTENSION_NAME);
        extensions.push_back(VK_EXT_VALIDATION_FEATURES_EXTENSION_NAME);
    }
    VkInstanceCreateInfo ici{};
    ici.sType = VK_STRUCTURE_TYPE_INSTANCE_CREATE_INFO;
    ici.pNext = validation ? &features : nullptr;
    ici.pApplicationInfo = &app;
    ici.enabledLayerCount = std::uint32_t(layers.size());
    ici.ppEnabledLayerNames = layers.data();
    ici.enabledExtensionCount = std::uint32_t(extensions.size());
    ici.ppEnabledExtensionNames = extensions.data();
    if (auto s = vk(vkCreateInstance(&ici, nullptr, &instance), "vkCreateInstance"); !s)
        return Error{s.message() + ": is a Vulkan 1.2 driver installed (mesa-vulkan-drivers)?"};
    if (validation) {
        auto create_messenger = reinterpret_cast<PFN_vkCreateDebugUtilsMessengerEXT>(
            vkGetInstanceProcAddr(instance, "vkCreateDebugUtilsMessengerEXT"));
        if (!create_messenger) return Error{"vkCreateDebugUtilsMessengerEXT is missing"};
        TRY(vk(create_messenger(instance, &mci, nullptr, &messenger), "vkCreateDebugUtilsMessengerEXT"));
    }

    // The first Vulkan 1.2 device with a graphics + compute queue family (discrete preferred):
    // the raster pass needs graphics, the tracer compute, and one queue keeps it simple.
    std::uint32_t count = 0;
    vkEnumeratePhysicalDevices(instance, &count, nullptr);
    std::vector<VkPhysicalDevice> devices(count);
    vkEnumeratePhysicalDevices(instance, &count, devices.data());
    bool found_discrete = false;
    for (VkPhysicalDevice candidate : devices) {
        VkPhysicalDeviceProperties props;
        vkGetPhysicalDeviceProperties(candidate, &props);
        if (props.apiVersion < VK_API_VERSION_1_2) continue;
        std::uint32_t n = 0;
        vkGetPhysicalDeviceQueueFamilyProperties(candidate, &n, nullptr);
        std::vector<VkQueueFamilyProperties> families(n);
        vkGetPhysicalDeviceQueueFamilyProperties(candidate, &n, families.data());
        for (std::uint32_t f = 0; f < n; ++f) {
            const VkQueueFlags need = VK_QUEUE_GRAPHICS_BIT | VK_QUEUE_COMPUTE_BIT;
            if ((families[f].queueFlags & need) != need) continue;
            const bool discrete = props.deviceType == VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU;
            if (gpu == VK_NULL_HANDLE || (discrete && !found_discrete)) {
                gpu = candidate;
                family = f;
                found_discrete = discrete;
            }
            break;
        }
    }
    if (gpu == VK_NULL_HANDLE) return Error{"no Vulkan 1.2 device with a graphics + compute queue family"};

    // The formats this program renders into.
    struct Need {
        VkFormat format;
        VkFormatFeatureFlags features;
        const char* name;
    };
    for (const Need& need :
         {Need{VK_FORMAT_R8G8B8A8_UNORM, VK_FORMAT_FEATURE_STORAGE_IMAGE_BIT | VK_FORMAT_FEATURE_COLOR_ATTACHMENT_BIT,
               "R8G8B8A8_UNORM storage + colour attachment"},
          Need{VK_FORMAT_R32_SFLOAT, VK_FORMAT_FEATURE_STORAGE_IMAGE_BIT, "R32_SFLOAT storage"},
          Need{VK_FORMAT_D32_SFLOAT, VK_FORMAT_FEATURE_DEPTH_STENCIL_ATTACHMENT_BIT, "D32_SFLOAT depth attachment"}}) {
        VkFormatProperties fp;
        vkGetPhysicalDeviceFormatProperties(gpu, need.format, &fp);
        if ((fp.optimalTilingFeatures & need.features) != need.features)
            return Error{std::string("the device does not support ") + need.name};
    }

    // The optional features vkadf's own mode enables where supported, so the tracer behaves
    // the same on a borrowed device.
    VkPhysicalDeviceFeatures supported{};
    vkGetPhysicalDeviceFeatures(gpu, &supported);
    VkPhysicalDeviceFeatures enabled{};
    enabled.shaderStorageImageWriteWithoutFormat = supported.shaderStorageImageWriteWithoutFormat;
    write_without_format = supported.shaderStorageImageWriteWithoutFormat == VK_TRUE;
    enabled.shaderInt16 = supported.shaderInt16;
    const float priority = 1.0f;
    VkDeviceQueueCreateInfo qci{};
    qci.sType = VK_STRUCTURE_TYPE_DEVICE_QUEUE_CREATE_INFO;
    qci.queueFamilyIndex = family;
    qci.queueCount = 1;
    qci.pQueuePriorities = &priority;
    VkDeviceCreateInfo dci{};
    dci.sType = VK_STRUCTURE_TYPE_DEVICE_CREATE_INFO;
    dci.queueCreateInfoCount = 1;
    dci.pQueueCreateInfos = &qci;
    dci.pEnabledFeatures = &enabled;
    TRY(vk(vkCreateDevice(gpu, &dci, nullptr, &device), "vkCreateDevice"));
    vkGetDeviceQueue(device, family, 0, &queue);

    VkCommandPoolCreateInfo pci{};
    pci.sType = VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO;
    pci.queueFamilyIndex = family;
    return vk(vkCreateCommandPool(device, &pci, nullptr, &pool), "vkCreateCommandPool");
}

void Host::destroy() {
    if (device) {
        vkDestroyCommandPool(device, pool, nullptr);
        vkDestroyDevice(device, nullptr);
    }
    if (messenger) {
        auto destroy_messenger = reinterpret_cast<PFN_vkDestroyDebugUtilsMessengerEXT>(
            vkGetInstanceProcAddr(instance, "vkDestroyDebugUtilsMessengerEXT"));
        if (destroy_messenger) destroy_messenger(instance, messenger, nullptr);
    }
    if (instance) vkDestroyInstance(instance, nullptr);
    instance = VK_NULL_HANDLE;
    messenger = VK_NULL_HANDLE;
    device = VK_NULL_HANDLE;
    pool = VK_NULL_HANDLE;  // the messages stay: main reports them
}

vkadf::Result<std::uint32_t> Host::memory_type(std::uint32_t bits, VkMemoryPropertyFlags wanted) const {
    VkPhysicalDeviceMemoryProperties props;
    vkGetPhysicalDeviceMemoryProperties(gpu, &props);
    for (std::uint32_t i = 0; i < props.memoryTypeCount; ++i)
        if ((bits & (1u << i)) && (props.memoryTypes[i].propertyFlags & wanted) == wanted) return i;
    return Error{"no memory type with the needed properties"};
}

vkadf::Result<Buffer> create_buffer(const Host& host, VkDeviceSize size, VkBufferUsageFlags usage) {
    Buffer b;
    VkBufferCreateInfo bci{};
    bci.sType = VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO;
    bci.size = size;
    bci.usage = usage;
    bci.sharingMode = VK_SHARING_MODE_EXCLUSIVE;
    TRY(vk(vkCreateBuffer(host.device, &bci, nullptr, &b.buffer), "vkCreateBuffer"));
    VkMemoryRequirements req;
    vkGetBufferMemoryRequirements(host.device, b.buffer, &req);
    auto type = host.memory_type(req.memoryTypeBits,
                                 VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT | VK_MEMORY_PROPERTY_HOST_COHERENT_BIT);
    if (!type) {
        vkDestroyBuffer(host.device, b.buffer, nullptr);
        return type.error();
    }
    VkMemoryAllocateInfo mai{};
    mai.sType = VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO;
    mai.allocationSize = req.size;
    mai.memoryTypeIndex = *type;
    VkResult r = vkAllocateMemory(host.device, &mai, nullptr, &b.memory);
    if (r == VK_SUCCESS) r = vkBindBufferMemory(host.device, b.buffer, b.memory, 0);
    if (r == VK_SUCCESS) r = vkMapMemory(host.device, b.memory, 0, VK_WHOLE_SIZE, 0, &b.mapped);
    if (r != VK_SUCCESS) {
        vkDestroyBuffer(host.device, b.buffer, nullptr);
        vkFreeMemory(host.device, b.memory, nullptr);
        return Error{"allocating a " + std::to_string(size) + "-byte host-visible buffer failed"};
    }
    return b;
}
void destroy(const Host& host, Buffer& b) {
    vkDestroyBuffer(host.device, b.buffer, nullptr);
    vkFreeMemory(host.device, b.memory, nullptr);  // unmaps too
    b = Buffer{};
}

vkadf::Result<Image> create_image(const Host& host, VkFormat format, VkImageUsageFlags usage, VkImageAspectFlags aspect,
                                  std::uint32_t width, std::uint32_t height) {
    Image im;
    VkImageCreateInfo ici{};
    ici.sType = VK_STRUCTURE_TYPE_IMAGE_CREATE_INFO;
    ici.imageType = VK_IMAGE_TYPE_2D;
    ici.format = format;
    ici.extent = {width, height, 1};
    ici.mipLevels = 1;
    ici.arrayLayers = 1;
    ici.samples = VK_SAMPLE_COUNT_1_BIT;
    ici.tiling = VK_IMAGE_TILING_OPTIMAL;
    ici.usage = usage;
    ici.sharingMode = VK_SHARING_MODE_EXCLUSIVE;
    ici.initialLayout = VK_IMAGE_LAYOUT_UNDEFINED;
    TRY(vk(vkCreateImage(host.device, &ici, nullptr, &im.image), "vkCreateImage"));
    VkMemoryRequirements req;
    vkGetImageMemoryRequirements(host.device, im.image, &req);
    auto type = host.memory_type(req.memoryTypeBits, VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT);
    if (!type) type = host.memory_type(req.memoryTypeBits, 0);
    VkResult r = VK_ERROR_OUT_OF_DEVICE_MEMORY;
    if (type) {
        VkMemoryAllocateInfo mai{};
        mai.sType = VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO;
        mai.allocationSize = req.size;
        mai.memoryTypeIndex = *type;
        r = vkAllocateMemory(host.device, &mai, nullptr, &im.memory);
    }
    if (r == VK_SUCCESS) r = vkBindImageMemory(host.device, im.image, im.memory, 0);
    if (r == VK_SUCCESS) {
        VkImageViewCreateInfo vci{};
        vci.sType = VK_STRUCTURE_TYPE_IMAGE_VIEW_CREATE_INFO;
        vci.image = im.image;
        vci.viewType = VK_IMAGE_VIEW_TYPE_2D;
        vci.format = format;
        vci.subresourceRange = {aspect, 0, 1, 0, 1};
        r = vkCreateImageView(host.device, &vci, nullptr, &im.view);
    }
    if (r != VK_SUCCESS) {
        vkDestroyImage(host.device, im.image, nullptr);
        vkFreeMemory(host.device, im.memory, nullptr);
        return Error{"creating a " + std::to_string(width) + "x" + std::to_string(height) + " image failed (VkResult " +
                     std::to_string(int(r)) + ")"};
    }
    return im;
}
void destroy(const Host& host, Image& im) {
    vkDestroyImageView(host.device, im.view, nullptr);
    vkDestroyImage(host.device, im.image, nullptr);
    vkFreeMemory(host.device, im.memory, nullptr);
    im = Image{};
}

vkadf::Result<VkShaderModule> shader(const Host& host, const std::uint32_t* code, std::size_t bytes) {
    VkShaderModuleCreateInfo sci{};
    sci.sType = VK_STRUCTURE_TYPE_SHADER_MODULE_CREATE_INFO;
    sci.codeSize = bytes;
    sci.pCode = code;
    VkShaderModule module = VK_NULL_HANDLE;
    TRY(vk(vkCreateShaderModule(host.device, &sci, nullptr, &module), "vkCreateShaderModule"));
    return module;
}

// ---- The scene -------------------------------------------------------------------------------

struct Vertex {
    glm::vec3 position, normal;
};
// Push constants of raster.vert/.frag: 128 bytes, mat3 columns padded to vec4 (std430).
struct DrawConstants {
    glm::mat4 model_view_projection;
    glm::vec4 normal_matrix[3];
    glm::vec4 albedo;
};
static_assert(sizeof(DrawConstants) == 128);

// Vertices of the plane (6: the square [-1,1]^2 in xz, normal +y) then the cube [-1,1]^3 (36).
std::vector<Vertex> scene_vertices() {
    std::vector<Vertex> v = {{{-1, 0, -1}, {0, 1, 0}}, {{1, 0, -1}, {0, 1, 0}}, {{1, 0, 1}, {0, 1, 0}},
                             {{-1, 0, -1}, {0, 1, 0}}, {{1, 0, 1}, {0, 1, 0}},  {{-1, 0, 1}, {0, 1, 0}}};
    for (int axis = 0; axis < 3; ++axis)
        for (float side : {-1.0f, 1.0f}) {
            glm::vec3 n(0.0f), a(0.0f), b(0.0f);
            n[axis] = side;
            a[(axis + 1) % 3] = 1.0f;
            b[(axis + 2) % 3] = 1.0f;
            const glm::vec3 c[4] = {n - a - b, n + a - b, n + a + b, n - a + b};
            for (int k : {0, 1, 2, 0, 2, 3}) v.push_back({c[k], n});
        }
    return v;
}
constexpr std::uint32_t kPlaneFirst = 0, kPlaneCount = 6, kBoxFirst = 6, kBoxCount = 36;

constexpr float kPlaneHalf = 100.0f;
const glm::vec3 kPlaneAlbedo(0.25f, 0.40f, 0.65f);  // blue-grey
const glm::vec3 kBoxAlbedo(1.00f, 0.42f, 0.08f);    // orange
const glm::vec3 kClearColour(0.247f);               // sRGB-encoded: the tracer's background, linear 0.05
const glm::vec3 kLight = glm::normalize(glm::vec3(-0.8f, 1.0f, -0.3f));  // raster.frag's, towards the light

// A long box pierces the first ADF's body sideways: its left end, turned towards the camera,
// is in front of the ADF (hides it), its middle runs inside and behind it (hidden by it).
glm::mat4 box_model() {
    glm::mat4 m = glm::translate(glm::mat4(1.0f), glm::vec3(0.5f, 2.5f, 1.0f));
    m = glm::rotate(m, 0.6f, glm::vec3(0.0f, 1.0f, 0.0f));
    return glm::scale(m, glm::vec3(7.0f, 1.4f, 1.1f));
}
glm::mat4 plane_model() { return glm::scale(glm::mat4(1.0f), glm::vec3(kPlaneHalf, 1.0f, kPlaneHalf)); }

// Instance k of an ADF: scaled so its largest side is 10, standing on the plane (y = 0),
// the first at the origin, the next ones further left and back, each turned a little more.
glm::mat4 instance_model(const vkadf::Adf& adf, int k) {
    const glm::vec3 size = adf.bbox_max - adf.bbox_min;
    const float scale = 10.0f / std::max({size.x, size.y, size.z, 1e-6f});
    const glm::vec3 foot(0.5f * (adf.bbox_min.x + adf.bbox_max.x), adf.bbox_min.y,
                         0.5f * (adf.bbox_min.z + adf.bbox_max.z));
    glm::mat4 m = glm::translate(glm::mat4(1.0f), glm::vec3(-15.0f, 0.0f, -4.0f) * float(k));
    m = glm::rotate(m, 0.9f * float(k), glm::vec3(0.0f, 1.0f, 0.0f));
    m = glm::scale(m, glm::vec3(scale));
    return glm::translate(m, -foot);
}

struct View {
    glm::vec3 eye{12.0f, 12.0f, 28.0f};
    glm::mat4 view, projection, view_projection;
};
View make_view(std::uint32_t width, std::uint32_t height) {
    View v;
    v.view = glm::lookAtRH(v.eye, glm::vec3(-6.0f, 3.5f, -2.0f), glm::vec3(0.0f, 1.0f, 0.0f));
    // Vulkan clip conventions: depth 0..1, clip y pointing down.
    v.projection = glm::perspectiveRH_ZO(glm::radians(40.0f), float(width) / float(height), 1.0f, 200.0f);
    v.projection[1][1] *= -1.0f;
    v.view_projection = v.projection * v.view;
    return v;
}

// ---- What --probe reports ------------------------------------------------------------------

enum Colour { other, grey, orange, blue };
// The three layers tell apart by hue alone: the tracer shades grey, the box is orange and
// the plane blue-grey, whatever the light.
Colour classify(const std::uint8_t* rgba) {
    const int r = rgba[0], g = rgba[1], b = rgba[2];
    if (std::max({r, g, b}) - std::min({r, g, b}) <= 12) return grey;
    if (r > g + 30 && g > b + 30) return orange;
    if (b > r + 30) return blue;
    return other;
}

// First hit of the ray o + t d (t > 0) with the cube [-1,1]^3 placed by `model`; +inf if none.
float hit_box(const glm::mat4& model, glm::vec3 o, glm::vec3 d) {
    const glm::mat4 inv = glm::inverse(model);
    const glm::vec3 lo = glm::vec3(inv * glm::vec4(o, 1.0f)), ld = glm::vec3(inv * glm::vec4(d, 0.0f));
    float t0 = 0.0f, t1 = INFINITY;
    for (int a = 0; a < 3; ++a) {
        if (std::abs(ld[a]) < 1e-12f) {
            if (std::abs(lo[a]) > 1.0f) return INFINITY;
            continue;
        }
        float ta = (-1.0f - lo[a]) / ld[a], tb = (1.0f - lo[a]) / ld[a];
        if (ta > tb) std::swap(ta, tb);
        t0 = std::max(t0, ta);
        t1 = std::min(t1, tb);
    }
    return t0 <= t1 && t0 > 0.0f ? t0 : INFINITY;
}

// Works out per pixel, on the CPU, which layer must win, from the traced hw_depth (read back
// before compositing) and an exact ray cast of the box and plane, and checks the composite's
// colour there. Only pixels whose 3x3 neighbourhood is all of one kind count, so silhouettes
// (where the GPU's rasterization and the CPU's ray cast may disagree by a pixel) are left out.
std::string probe_report(const View& view, std::uint32_t w, std::uint32_t h, const std::vector<std::uint8_t>& rgba,
                         const std::vector<std::vector<float>>& hw_depths) {
    enum Kind { none = 0, adf_over_box = 1, box_over_adf = 2, plane = 3 };
    const glm::mat4 inv = glm::inverse(view.view_projection), box = box_model();
    std::vector<int> kind(std::size_t(w) * h, none);
    for (std::uint32_t j = 0; j < h; ++j)
        for (std::uint32_t i = 0; i < w; ++i) {
            const std::size_t p = std::size_t(j) * w + i;
            // Pixel centre in Vulkan NDC (y down, like the image rows).
            const glm::vec2 ndc(2.0f * (float(i) + 0.5f) / float(w) - 1.0f, 2.0f * (float(j) + 0.5f) / float(h) - 1.0f);
            const glm::vec4 far = inv * glm::vec4(ndc, 1.0f, 1.0f);
            const glm::vec3 d = glm::normalize(glm::vec3(far) / far.w - view.eye);
            float adf_depth = 1.0f;
            for (const auto& hd : hw_depths) adf_depth = std::min(adf_depth, hd[p]);
            float t_adf = INFINITY;
            if (adf_depth < 1.0f) {
                const glm::vec4 q = inv * glm::vec4(ndc, adf_depth, 1.0f);
                t_adf = glm::length(glm::vec3(q) / q.w - view.eye);
            }
            const float t_box = hit_box(box, view.eye, d);
            float t_plane = d.y < 0.0f ? -view.eye.y / d.y : INFINITY;
            const glm::vec3 on_plane = view.eye + t_plane * d;
            if (std::abs(on_plane.x) > kPlaneHalf || std::abs(on_plane.z) > kPlaneHalf) t_plane = INFINITY;
            const float margin = 0.05f;  // world units; the ADF is 10 tall
            if (std::isfinite(t_box) && std::isfinite(t_adf) && std::abs(t_box - t_adf) > margin)
                kind[p] = t_adf < t_box ? adf_over_box : box_over_adf;
            else if (std::isfinite(t_plane) && !std::isfinite(t_box) && !std::isfinite(t_adf))
                kind[p] = plane;
        }
    std::vector<std::size_t> interior[4];
    for (std::uint32_t j = 1; j + 1 < h; ++j)
        for (std::uint32_t i = 1; i + 1 < w; ++i) {
            const std::size_t p = std::size_t(j) * w + i;
            bool same = kind[p] != none;
            for (int dj = -1; dj <= 1 && same; ++dj)
                for (int di = -1; di <= 1; ++di) same = same && kind[p + std::ptrdiff_t(dj) * w + di] == kind[p];
            if (same) interior[kind[p]].push_back(p);
        }
    std::string json = "{\"width\": " + std::to_string(w) + ", \"height\": " + std::to_string(h);
    const char* names[4] = {"", "adf_over_box", "box_over_adf", "plane"};
    const Colour expected[4] = {other, grey, orange, blue};
    for (int k = 1; k <= 3; ++k) {
        std::size_t wrong = 0;
        for (std::size_t p : interior[k]) wrong += classify(&rgba[4 * p]) != expected[k];
        json += ", \"" + std::string(names[k]) + "\": {\"pixels\": " + std::to_string(interior[k].size()) +
                ", \"wrong\": " + std::to_string(wrong);
        if (!interior[k].empty()) {
            const std::size_t p = interior[k][interior[k].size() / 2];  // a typical one
            json += ", \"probe\": [" + std::to_string(p % w) + ", " + std::to_string(p / w) + "], \"colour\": [" +
                    std::to_string(rgba[4 * p]) + ", " + std::to_string(rgba[4 * p + 1]) + ", " +
                    std::to_string(rgba[4 * p + 2]) + "]";
        }
        json += "}";
    }
    return json;
}

// ---- The frame -------------------------------------------------------------------------------

struct Instance {
    std::size_t adf = 0;  // index into the uploaded ADFs
    glm::mat4 model{1.0f};
    Image colour, hw_depth;       // the tracer's targets (storage, GENERAL)
    vkadf::TraceBinding binding;  // one per set of targets
    VkDescriptorSet composite_set = VK_NULL_HANDLE;
};

// Everything the host creates on its device, destroyed in reverse by `destroy` below.
struct Objects {
    std::vector<vkadf::Adf> adfs;
    vkadf::GpuAdf gpu;  // every ADF, in one upload
    vkadf::HostLightingBinding lighting_binding;
    Image light;  // the host-lighting pass's output: r shadow, g occlusion
    std::vector<Instance> instances;
    Image colour, depth;  // raster attachments
    Buffer vertices, readback;
    VkRenderPass render_pass = VK_NULL_HANDLE, depth_pass = VK_NULL_HANDLE;
    VkFramebuffer framebuffer = VK_NULL_HANDLE, depth_framebuffer = VK_NULL_HANDLE;
    VkPipelineLayout raster_layout = VK_NULL_HANDLE, composite_layout = VK_NULL_HANDLE;
    VkPipeline raster = VK_NULL_HANDLE, composite = VK_NULL_HANDLE, depth_only = VK_NULL_HANDLE;
    VkDescriptorSetLayout composite_set_layout = VK_NULL_HANDLE, raster_set_layout = VK_NULL_HANDLE;
    VkDescriptorSet raster_set = VK_NULL_HANDLE;  // the light image, for raster.frag
    VkDescriptorPool descriptor_pool = VK_NULL_HANDLE;
    VkFence fence = VK_NULL_HANDLE;
    VkCommandBuffer cmd = VK_NULL_HANDLE;
};

Result<void> create_render_pass(const Host& host, Objects& o, std::uint32_t w, std::uint32_t h) {
    VkAttachmentDescription att[2]{};
    att[0].format = VK_FORMAT_R8G8B8A8_UNORM;
    att[0].samples = VK_SAMPLE_COUNT_1_BIT;
    att[0].loadOp = VK_ATTACHMENT_LOAD_OP_CLEAR;
    att[0].storeOp = VK_ATTACHMENT_STORE_OP_STORE;
    att[0].stencilLoadOp = VK_ATTACHMENT_LOAD_OP_DONT_CARE;
    att[0].stencilStoreOp = VK_ATTACHMENT_STORE_OP_DONT_CARE;
    att[0].initialLayout = VK_IMAGE_LAYOUT_UNDEFINED;
    att[0].finalLayout = VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL;  // read back next
    // The depth comes from the pre-pass (create_depth_pass), read by the host lighting since.
    att[1] = att[0];
    att[1].format = VK_FORMAT_D32_SFLOAT;
    att[1].loadOp = VK_ATTACHMENT_LOAD_OP_LOAD;
    att[1].storeOp = VK_ATTACHMENT_STORE_OP_DONT_CARE;
    att[1].initialLayout = VK_IMAGE_LAYOUT_DEPTH_STENCIL_READ_ONLY_OPTIMAL;
    att[1].finalLayout = VK_IMAGE_LAYOUT_DEPTH_STENCIL_ATTACHMENT_OPTIMAL;
    const VkAttachmentReference colour_ref{0, VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL};
    const VkAttachmentReference depth_ref{1, VK_IMAGE_LAYOUT_DEPTH_STENCIL_ATTACHMENT_OPTIMAL};
    VkSubpassDescription subpass{};
    subpass.pipelineBindPoint = VK_PIPELINE_BIND_POINT_GRAPHICS;
    subpass.colorAttachmentCount = 1;
    subpass.pColorAttachments = &colour_ref;
    subpass.pDepthStencilAttachment = &depth_ref;
    // In: the depth's layout transition and writes after the host lighting's reads of it (the
    // pre-pass's own dependency made its writes visible here); the colour is fresh. Out: the
    // colour writes before the read-back copy.
    VkSubpassDependency deps[2]{};
    deps[0].srcSubpass = VK_SUBPASS_EXTERNAL;
    deps[0].dstSubpass = 0;
    deps[0].srcStageMask = VK_PIPELINE_STAGE_COLOR_ATTACHMENT_OUTPUT_BIT | VK_PIPELINE_STAGE_EARLY_FRAGMENT_TESTS_BIT |
                           VK_PIPELINE_STAGE_LATE_FRAGMENT_TESTS_BIT | VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT;
    deps[0].dstStageMask = VK_PIPELINE_STAGE_COLOR_ATTACHMENT_OUTPUT_BIT | VK_PIPELINE_STAGE_EARLY_FRAGMENT_TESTS_BIT |
                           VK_PIPELINE_STAGE_LATE_FRAGMENT_TESTS_BIT;
    deps[0].dstAccessMask = VK_ACCESS_COLOR_ATTACHMENT_WRITE_BIT | VK_ACCESS_COLOR_ATTACHMENT_READ_BIT |
                            VK_ACCESS_DEPTH_STENCIL_ATTACHMENT_WRITE_BIT | VK_ACCESS_DEPTH_STENCIL_ATTACHMENT_READ_BIT;
    deps[1].srcSubpass = 0;
    deps[1].dstSubpass = VK_SUBPASS_EXTERNAL;
    deps[1].srcStageMask = VK_PIPELINE_STAGE_COLOR_ATTACHMENT_OUTPUT_BIT;
    deps[1].srcAccessMask = VK_ACCESS_COLOR_ATTACHMENT_WRITE_BIT;
    deps[1].dstStageMask = VK_PIPELINE_STAGE_TRANSFER_BIT;
    deps[1].dstAccessMask = VK_ACCESS_TRANSFER_READ_BIT;
    VkRenderPassCreateInfo rci{};
    rci.sType = VK_STRUCTURE_TYPE_RENDER_PASS_CREATE_INFO;
    rci.attachmentCount = 2;
    rci.pAttachments = att;
    rci.subpassCount = 1;
    rci.pSubpasses = &subpass;
    rci.dependencyCount = 2;
    rci.pDependencies = deps;
    TRY(vk(vkCreateRenderPass(host.device, &rci, nullptr, &o.render_pass), "vkCreateRenderPass"));
    const VkImageView views[2] = {o.colour.view, o.depth.view};
    VkFramebufferCreateInfo fci{};
    fci.sType = VK_STRUCTURE_TYPE_FRAMEBUFFER_CREATE_INFO;
    fci.renderPass = o.render_pass;
    fci.attachmentCount = 2;
    fci.pAttachments = views;
    fci.width = w;
    fci.height = h;
    fci.layers = 1;
    return vk(vkCreateFramebuffer(host.device, &fci, nullptr, &o.framebuffer), "vkCreateFramebuffer");
}

// The depth pre-pass: the plane's and the box's depth alone, which the host lighting reads
// (sampled, depth aspect) before the colour pass draws them again with the same depth.
Result<void> create_depth_pass(const Host& host, Objects& o, std::uint32_t w, std::uint32_t h) {
    VkAttachmentDescription att{};
    att.format = VK_FORMAT_D32_SFLOAT;
    att.samples = VK_SAMPLE_COUNT_1_BIT;
    att.loadOp = VK_ATTACHMENT_LOAD_OP_CLEAR;
    att.storeOp = VK_ATTACHMENT_STORE_OP_STORE;
    att.stencilLoadOp = VK_ATTACHMENT_LOAD_OP_DONT_CARE;
    att.stencilStoreOp = VK_ATTACHMENT_STORE_OP_DONT_CARE;
    att.initialLayout = VK_IMAGE_LAYOUT_UNDEFINED;
    att.finalLayout = VK_IMAGE_LAYOUT_DEPTH_STENCIL_READ_ONLY_OPTIMAL;
    const VkAttachmentReference depth_ref{0, VK_IMAGE_LAYOUT_DEPTH_STENCIL_ATTACHMENT_OPTIMAL};
    VkSubpassDescription subpass{};
    subpass.pipelineBindPoint = VK_PIPELINE_BIND_POINT_GRAPHICS;
    subpass.pDepthStencilAttachment = &depth_ref;
    // In: a fresh image. Out: the depth writes before the host lighting's compute reads and
    // the colour pass's depth test.
    VkSubpassDependency deps[2]{};
    deps[0].srcSubpass = VK_SUBPASS_EXTERNAL;
    deps[0].dstSubpass = 0;
    deps[0].srcStageMask = VK_PIPELINE_STAGE_EARLY_FRAGMENT_TESTS_BIT | VK_PIPELINE_STAGE_LATE_FRAGMENT_TESTS_BIT;
    deps[0].dstStageMask = deps[0].srcStageMask;
    deps[0].dstAccessMask = VK_ACCESS_DEPTH_STENCIL_ATTACHMENT_WRITE_BIT | VK_ACCESS_DEPTH_STENCIL_ATTACHMENT_READ_BIT;
    deps[1].srcSubpass = 0;
    deps[1].dstSubpass = VK_SUBPASS_EXTERNAL;
    deps[1].srcStageMask = VK_PIPELINE_STAGE_EARLY_FRAGMENT_TESTS_BIT | VK_PIPELINE_STAGE_LATE_FRAGMENT_TESTS_BIT;
    deps[1].srcAccessMask = VK_ACCESS_DEPTH_STENCIL_ATTACHMENT_WRITE_BIT;
    deps[1].dstStageMask = VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT | VK_PIPELINE_STAGE_EARLY_FRAGMENT_TESTS_BIT |
                           VK_PIPELINE_STAGE_LATE_FRAGMENT_TESTS_BIT;
    deps[1].dstAccessMask = VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_DEPTH_STENCIL_ATTACHMENT_READ_BIT |
                            VK_ACCESS_DEPTH_STENCIL_ATTACHMENT_WRITE_BIT;
    VkRenderPassCreateInfo rci{};
    rci.sType = VK_STRUCTURE_TYPE_RENDER_PASS_CREATE_INFO;
    rci.attachmentCount = 1;
    rci.pAttachments = &att;
    rci.subpassCount = 1;
    rci.pSubpasses = &subpass;
    rci.dependencyCount = 2;
    rci.pDependencies = deps;
    TRY(vk(vkCreateRenderPass(host.device, &rci, nullptr, &o.depth_pass), "vkCreateRenderPass (depth)"));
    VkFramebufferCreateInfo fci{};
    fci.sType = VK_STRUCTURE_TYPE_FRAMEBUFFER_CREATE_INFO;
    fci.renderPass = o.depth_pass;
    fci.attachmentCount = 1;
    fci.pAttachments = &o.depth.view;
    fci.width = w;
    fci.height = h;
    fci.layers = 1;
    return vk(vkCreateFramebuffer(host.device, &fci, nullptr, &o.depth_framebuffer), "vkCreateFramebuffer (depth)");
}

// Both pipelines draw in the one subpass, depth test LESS with depth writes: first the
// geometry, then one full-screen composite per traced ADF.
Result<void> create_pipelines(const Host& host, Objects& o, std::uint32_t w, std::uint32_t h) {
    VkDescriptorSetLayoutBinding light_binding{0, VK_DESCRIPTOR_TYPE_STORAGE_IMAGE, 1, VK_SHADER_STAGE_FRAGMENT_BIT,
                                               nullptr};
    VkDescriptorSetLayoutCreateInfo light_set{};
    light_set.sType = VK_STRUCTURE_TYPE_DESCRIPTOR_SET_LAYOUT_CREATE_INFO;
    light_set.bindingCount = 1;
    light_set.pBindings = &light_binding;
    TRY(vk(vkCreateDescriptorSetLayout(host.device, &light_set, nullptr, &o.raster_set_layout),
           "vkCreateDescriptorSetLayout (raster)"));
    VkPushConstantRange range{VK_SHADER_STAGE_VERTEX_BIT | VK_SHADER_STAGE_FRAGMENT_BIT, 0, sizeof(DrawConstants)};
    VkPipelineLayoutCreateInfo lci{};
    lci.sType = VK_STRUCTURE_TYPE_PIPELINE_LAYOUT_CREATE_INFO;
    lci.setLayoutCount = 1;
    lci.pSetLayouts = &o.raster_set_layout;
    lci.pushConstantRangeCount = 1;
    lci.pPushConstantRanges = &range;
    TRY(vk(vkCreatePipelineLayout(host.device, &lci, nullptr, &o.raster_layout), "vkCreatePipelineLayout"));

    VkDescriptorSetLayoutBinding bindings[2]{};
    for (std::uint32_t b = 0; b < 2; ++b) {
        bindings[b].binding = b;
        bindings[b].descriptorType = VK_DESCRIPTOR_TYPE_STORAGE_IMAGE;
        bindings[b].descriptorCount = 1;
        bindings[b].stageFlags = VK_SHADER_STAGE_FRAGMENT_BIT;
    }
    VkDescriptorSetLayoutCreateInfo sci{};
    sci.sType = VK_STRUCTURE_TYPE_DESCRIPTOR_SET_LAYOUT_CREATE_INFO;
    sci.bindingCount = 2;
    sci.pBindings = bindings;
    TRY(vk(vkCreateDescriptorSetLayout(host.device, &sci, nullptr, &o.composite_set_layout),
           "vkCreateDescriptorSetLayout"));
    VkPipelineLayoutCreateInfo cli{};
    cli.sType = VK_STRUCTURE_TYPE_PIPELINE_LAYOUT_CREATE_INFO;
    cli.setLayoutCount = 1;
    cli.pSetLayouts = &o.composite_set_layout;
    TRY(vk(vkCreatePipelineLayout(host.device, &cli, nullptr, &o.composite_layout), "vkCreatePipelineLayout"));

    VkShaderModule modules[4]{};
    auto rv = shader(host, raster_vert_spirv, sizeof raster_vert_spirv);
    auto rf = shader(host, raster_frag_spirv, sizeof raster_frag_spirv);
    auto cv = shader(host, composite_vert_spirv, sizeof composite_vert_spirv);
    auto cf = shader(host, composite_frag_spirv, sizeof composite_frag_spirv);
    if (rv) modules[0] = *rv;
    if (rf) modules[1] = *rf;
    if (cv) modules[2] = *cv;
    if (cf) modules[3] = *cf;
    Result<void> status = !rv   ? Result<void>(rv.error())
                          : !rf ? Result<void>(rf.error())
                          : !cv ? Result<void>(cv.error())
                          : !cf ? Result<void>(cf.error())
                                : vkadf::success();

    const VkVertexInputBindingDescription vertex_binding{0, sizeof(Vertex), VK_VERTEX_INPUT_RATE_VERTEX};
    const VkVertexInputAttributeDescription attributes[2] = {
        {0, 0, VK_FORMAT_R32G32B32_SFLOAT, offsetof(Vertex, position)},
        {1, 0, VK_FORMAT_R32G32B32_SFLOAT, offsetof(Vertex, normal)}};
    VkPipelineVertexInputStateCreateInfo vertex_input{};
    vertex_input.sType = VK_STRUCTURE_TYPE_PIPELINE_VERTEX_INPUT_STATE_CREATE_INFO;
    VkPipelineInputAssemblyStateCreateInfo assembly{};
    assembly.sType = VK_STRUCTURE_TYPE_PIPELINE_INPUT_ASSEMBLY_STATE_CREATE_INFO;
    assembly.topology = VK_PRIMITIVE_TOPOLOGY_TRIANGLE_LIST;
    const VkViewport viewport{0.0f, 0.0f, float(w), float(h), 0.0f, 1.0f};
    const VkRect2D scissor{{0, 0}, {w, h}};
    VkPipelineViewportStateCreateInfo viewport_state{};
    viewport_state.sType = VK_STRUCTURE_TYPE_PIPELINE_VIEWPORT_STATE_CREATE_INFO;
    viewport_state.viewportCount = 1;
    viewport_state.pViewports = &viewport;
    viewport_state.scissorCount = 1;
    viewport_state.pScissors = &scissor;
    VkPipelineRasterizationStateCreateInfo raster{};
    raster.sType = VK_STRUCTURE_TYPE_PIPELINE_RASTERIZATION_STATE_CREATE_INFO;
    raster.polygonMode = VK_POLYGON_MODE_FILL;
    raster.cullMode = VK_CULL_MODE_NONE;
    raster.lineWidth = 1.0f;
    VkPipelineMultisampleStateCreateInfo multisample{};
    multisample.sType = VK_STRUCTURE_TYPE_PIPELINE_MULTISAMPLE_STATE_CREATE_INFO;
    multisample.rasterizationSamples = VK_SAMPLE_COUNT_1_BIT;
    VkPipelineDepthStencilStateCreateInfo depth{};
    depth.sType = VK_STRUCTURE_TYPE_PIPELINE_DEPTH_STENCIL_STATE_CREATE_INFO;
    depth.depthTestEnable = VK_TRUE;
    depth.depthWriteEnable = VK_TRUE;
    depth.depthCompareOp = VK_COMPARE_OP_LESS_OR_EQUAL;  // the pre-pass drew the same triangles with the same shader
    VkPipelineColorBlendAttachmentState blend_attachment{};
    blend_attachment.colorWriteMask =
        VK_COLOR_COMPONENT_R_BIT | VK_COLOR_COMPONENT_G_BIT | VK_COLOR_COMPONENT_B_BIT | VK_COLOR_COMPONENT_A_BIT;
    VkPipelineColorBlendStateCreateInfo blend{};
    blend.sType = VK_STRUCTURE_TYPE_PIPELINE_COLOR_BLEND_STATE_CREATE_INFO;
    blend.attachmentCount = 1;
    blend.pAttachments = &blend_attachment;

    VkPipelineShaderStageCreateInfo stages[2]{};
    for (auto& s : stages) {
        s.sType = VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO;
        s.pName = "main";
    }
    stages[0].stage = VK_SHADER_STAGE_VERTEX_BIT;
    stages[1].stage = VK_SHADER_STAGE_FRAGMENT_BIT;
    VkGraphicsPipelineCreateInfo pci{};
    pci.sType = VK_STRUCTURE_TYPE_GRAPHICS_PIPELINE_CREATE_INFO;
    pci.stageCount = 2;
    pci.pStages = stages;
    pci.pVertexInputState = &vertex_input;
    pci.pInputAssemblyState = &assembly;
    pci.pViewportState = &viewport_state;
    pci.pRasterizationState = &raster;
    pci.pMultisampleState = &multisample;
    pci.pDepthStencilState = &depth;
    pci.pColorBlendState = &blend;
    pci.renderPass = o.render_pass;
    pci.subpass = 0;
    if (status) {
        stages[0].module = modules[0];
        stages[1].module = modules[1];
        vertex_input.vertexBindingDescriptionCount = 1;
        vertex_input.pVertexBindingDescriptions = &vertex_binding;
        vertex_input.vertexAttributeDescriptionCount = 2;
        vertex_input.pVertexAttributeDescriptions = attributes;
        pci.layout = o.raster_layout;
        status = vk(vkCreateGraphicsPipelines(host.device, VK_NULL_HANDLE, 1, &pci, nullptr, &o.raster),
                    "vkCreateGraphicsPipelines (raster)");
    }
    if (status) {  // the pre-pass: the vertex shader alone, into the depth pass
        VkPipelineColorBlendStateCreateInfo no_colour{};
        no_colour.sType = VK_STRUCTURE_TYPE_PIPELINE_COLOR_BLEND_STATE_CREATE_INFO;
        VkGraphicsPipelineCreateInfo depth_only = pci;
        depth_only.stageCount = 1;
        depth_only.pColorBlendState = &no_colour;
        depth_only.renderPass = o.depth_pass;
        status = vk(vkCreateGraphicsPipelines(host.device, VK_NULL_HANDLE, 1, &depth_only, nullptr, &o.depth_only),
                    "vkCreateGraphicsPipelines (depth pre-pass)");
    }
    if (status) {
        stages[0].module = modules[2];
        stages[1].module = modules[3];
        vertex_input = VkPipelineVertexInputStateCreateInfo{};
        vertex_input.sType = VK_STRUCTURE_TYPE_PIPELINE_VERTEX_INPUT_STATE_CREATE_INFO;
        pci.layout = o.composite_layout;
        status = vk(vkCreateGraphicsPipelines(host.device, VK_NULL_HANDLE, 1, &pci, nullptr, &o.composite),
                    "vkCreateGraphicsPipelines (composite)");
    }
    for (VkShaderModule m : modules) vkDestroyShaderModule(host.device, m, nullptr);
    return status;
}

Result<void> create_composite_sets(const Host& host, Objects& o) {
    const auto n = std::uint32_t(o.instances.size());
    const VkDescriptorPoolSize size{VK_DESCRIPTOR_TYPE_STORAGE_IMAGE, 2 * n + 1};
    VkDescriptorPoolCreateInfo pci{};
    pci.sType = VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO;
    pci.maxSets = n + 1;
    pci.poolSizeCount = 1;
    pci.pPoolSizes = &size;
    TRY(vk(vkCreateDescriptorPool(host.device, &pci, nullptr, &o.descriptor_pool), "vkCreateDescriptorPool"));
    for (Instance& inst : o.instances) {
        VkDescriptorSetAllocateInfo ai{};
        ai.sType = VK_STRUCTURE_TYPE_DESCRIPTOR_SET_ALLOCATE_INFO;
        ai.descriptorPool = o.descriptor_pool;
        ai.descriptorSetCount = 1;
        ai.pSetLayouts = &o.composite_set_layout;
        TRY(vk(vkAllocateDescriptorSets(host.device, &ai, &inst.composite_set), "vkAllocateDescriptorSets"));
        const VkDescriptorImageInfo images[2] = {{VK_NULL_HANDLE, inst.colour.view, VK_IMAGE_LAYOUT_GENERAL},
                                                 {VK_NULL_HANDLE, inst.hw_depth.view, VK_IMAGE_LAYOUT_GENERAL}};
        VkWriteDescriptorSet write{};
        write.sType = VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET;
        write.dstSet = inst.composite_set;
        write.descriptorCount = 2;
        write.descriptorType = VK_DESCRIPTOR_TYPE_STORAGE_IMAGE;
        write.pImageInfo = images;
        vkUpdateDescriptorSets(host.device, 1, &write, 0, nullptr);
    }
    VkDescriptorSetAllocateInfo ai{};
    ai.sType = VK_STRUCTURE_TYPE_DESCRIPTOR_SET_ALLOCATE_INFO;
    ai.descriptorPool = o.descriptor_pool;
    ai.descriptorSetCount = 1;
    ai.pSetLayouts = &o.raster_set_layout;
    TRY(vk(vkAllocateDescriptorSets(host.device, &ai, &o.raster_set), "vkAllocateDescriptorSets (raster)"));
    const VkDescriptorImageInfo light{VK_NULL_HANDLE, o.light.view, VK_IMAGE_LAYOUT_GENERAL};
    VkWriteDescriptorSet write{};
    write.sType = VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET;
    write.dstSet = o.raster_set;
    write.descriptorCount = 1;
    write.descriptorType = VK_DESCRIPTOR_TYPE_STORAGE_IMAGE;
    write.pImageInfo = &light;
    vkUpdateDescriptorSets(host.device, 1, &write, 0, nullptr);
    return vkadf::success();
}

VkImageMemoryBarrier image_barrier(VkImage image, VkImageLayout from, VkImageLayout to, VkAccessFlags src,
                                   VkAccessFlags dst) {
    VkImageMemoryBarrier b{};
    b.sType = VK_STRUCTURE_TYPE_IMAGE_MEMORY_BARRIER;
    b.srcAccessMask = src;
    b.dstAccessMask = dst;
    b.oldLayout = from;
    b.newLayout = to;
    b.srcQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED;
    b.dstQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED;
    b.image = image;
    b.subresourceRange = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 1, 0, 1};
    return b;
}

// Draws the plane and the box with one pipeline (the pre-pass's or the colour pass's).
void draw_geometry(VkCommandBuffer cmd, const Objects& o, const View& view) {
    const VkDeviceSize zero = 0;
    vkCmdBindVertexBuffers(cmd, 0, 1, &o.vertices.buffer, &zero);
    struct Object {
        glm::mat4 model;
        glm::vec3 albedo;
        std::uint32_t first, count;
    };
    for (const Object& ob : {Object{plane_model(), kPlaneAlbedo, kPlaneFirst, kPlaneCount},
                             Object{box_model(), kBoxAlbedo, kBoxFirst, kBoxCount}}) {
        DrawConstants dc{};
        dc.model_view_projection = view.view_projection * ob.model;
        const glm::mat3 n = glm::transpose(glm::inverse(glm::mat3(ob.model)));
        for (int c = 0; c < 3; ++c) dc.normal_matrix[c] = glm::vec4(n[c], 0.0f);
        dc.albedo = glm::vec4(ob.albedo, 1.0f);
        vkCmdPushConstants(cmd, o.raster_layout, VK_SHADER_STAGE_VERTEX_BIT | VK_SHADER_STAGE_FRAGMENT_BIT, 0,
                           sizeof dc, &dc);
        vkCmdDraw(cmd, ob.count, 1, ob.first, 0);
    }
}

// Where the ADF instances are, as vkadf takes them.
std::vector<vkadf::TraceInstance> trace_instances(const Objects& o) {
    std::vector<vkadf::TraceInstance> instances;
    for (std::size_t k = 0; k < o.instances.size(); ++k)
        instances.push_back(
            {std::uint32_t(o.instances[k].adf), glm::dmat4(o.instances[k].model), std::uint32_t(k), glm::vec3(1.0f)});
    return instances;
}

// The whole frame in one command buffer. The read-back buffer holds the composite colour
// (w*h RGBA8), then each instance's hw_depth (w*h floats), then the host-lighting factors (w*h
// RGBA8).
Result<void> record_frame(Objects& o, vkadf::Tracer& tracer, vkadf::HostLighting& lighting, bool host_lighting,
                          const View& view, const vkadf::TraceCamera& camera, std::uint32_t w, std::uint32_t h) {
    VkCommandBuffer cmd = o.cmd;
    VkCommandBufferBeginInfo bi{};
    bi.sType = VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO;
    bi.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
    TRY(vk(vkBeginCommandBuffer(cmd, &bi), "vkBeginCommandBuffer"));

    // 1. Tracer targets to GENERAL, made available to the compute shader's writes (tracer.h:
    //    "before"). Fresh images: nothing earlier to wait for, so TOP_OF_PIPE and no access.
    //    The host-lighting output likewise (host_lighting.h: "before").
    std::vector<VkImageMemoryBarrier> barriers;
    for (const Instance& inst : o.instances)
        for (VkImage image : {inst.colour.image, inst.hw_depth.image})
            barriers.push_back(image_barrier(image, VK_IMAGE_LAYOUT_UNDEFINED, VK_IMAGE_LAYOUT_GENERAL, 0,
                                             VK_ACCESS_SHADER_WRITE_BIT));
    barriers.push_back(image_barrier(o.light.image, VK_IMAGE_LAYOUT_UNDEFINED, VK_IMAGE_LAYOUT_GENERAL, 0,
                                     VK_ACCESS_SHADER_WRITE_BIT));
    vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, 0, 0, nullptr, 0,
                         nullptr, std::uint32_t(barriers.size()), barriers.data());

    // 2. The depth pre-pass of the plane and the box; its render pass leaves the depth in
    //    DEPTH_STENCIL_READ_ONLY_OPTIMAL, visible to compute reads (its outgoing dependency).
    VkClearValue depth_clear{};
    depth_clear.depthStencil = {1.0f, 0};
    VkRenderPassBeginInfo dbi{};
    dbi.sType = VK_STRUCTURE_TYPE_RENDER_PASS_BEGIN_INFO;
    dbi.renderPass = o.depth_pass;
    dbi.framebuffer = o.depth_framebuffer;
    dbi.renderArea = {{0, 0}, {w, h}};
    dbi.clearValueCount = 1;
    dbi.pClearValues = &depth_clear;
    vkCmdBeginRenderPass(cmd, &dbi, VK_SUBPASS_CONTENTS_INLINE);
    vkCmdBindPipeline(cmd, VK_PIPELINE_BIND_POINT_GRAPHICS, o.depth_only);
    draw_geometry(cmd, o, view);
    vkCmdEndRenderPass(cmd);

    // 3. One dispatch per instance (each into its own targets, composited below) with the
    //    raster's camera; then the host lighting of the plane and the box by all instances,
    //    from the pre-pass's depth (normals derived from it), towards raster.frag's light.
    vkadf::TraceOptions options;
    options.depth = false;  // only colour and hw_depth are bound
    options.normal = false;
    options.hw_depth = true;
    const std::vector<vkadf::TraceInstance> instances = trace_instances(o);
    for (std::size_t k = 0; k < o.instances.size(); ++k)
        TRY(tracer.record(cmd, o.instances[k].binding, o.gpu, camera, options, std::span(&instances[k], 1)));
    vkadf::HostLightingOptions light;
    light.light_direction = kLight;
    light.soft_shadows = light.ambient_occlusion = host_lighting;  // off: every factor 1
    TRY(lighting.record(cmd, o.lighting_binding, o.gpu, view.view, view.projection, light, instances));

    // 4. Tracer and host-lighting writes -> the fragment shaders' reads (tracer.h and
    //    host_lighting.h: "after"). Layouts stay GENERAL.
    barriers.clear();
    barriers.push_back(image_barrier(o.light.image, VK_IMAGE_LAYOUT_GENERAL, VK_IMAGE_LAYOUT_GENERAL,
                                     VK_ACCESS_SHADER_WRITE_BIT, VK_ACCESS_SHADER_READ_BIT));
    for (const Instance& inst : o.instances)
        for (VkImage image : {inst.colour.image, inst.hw_depth.image})
            barriers.push_back(image_barrier(image, VK_IMAGE_LAYOUT_GENERAL, VK_IMAGE_LAYOUT_GENERAL,
                                             VK_ACCESS_SHADER_WRITE_BIT, VK_ACCESS_SHADER_READ_BIT));
    vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_PIPELINE_STAGE_FRAGMENT_SHADER_BIT, 0, 0,
                         nullptr, 0, nullptr, std::uint32_t(barriers.size()), barriers.data());

    // 5. The raster pass: plane, box (lit with the factors), then the composites (same
    //    subpass: draw order and the depth test are all the ordering they need).
    VkClearValue clears[2]{};
    clears[0].color = {{kClearColour.r, kClearColour.g, kClearColour.b, 1.0f}};  // stored as is (UNORM)
    clears[1].depthStencil = {1.0f, 0};
    VkRenderPassBeginInfo rbi{};
    rbi.sType = VK_STRUCTURE_TYPE_RENDER_PASS_BEGIN_INFO;
    rbi.renderPass = o.render_pass;
    rbi.framebuffer = o.framebuffer;
    rbi.renderArea = {{0, 0}, {w, h}};
    rbi.clearValueCount = 2;
    rbi.pClearValues = clears;
    vkCmdBeginRenderPass(cmd, &rbi, VK_SUBPASS_CONTENTS_INLINE);
    vkCmdBindPipeline(cmd, VK_PIPELINE_BIND_POINT_GRAPHICS, o.raster);
    vkCmdBindDescriptorSets(cmd, VK_PIPELINE_BIND_POINT_GRAPHICS, o.raster_layout, 0, 1, &o.raster_set, 0, nullptr);
    draw_geometry(cmd, o, view);
    vkCmdBindPipeline(cmd, VK_PIPELINE_BIND_POINT_GRAPHICS, o.composite);
    for (const Instance& inst : o.instances) {
        vkCmdBindDescriptorSets(cmd, VK_PIPELINE_BIND_POINT_GRAPHICS, o.composite_layout, 0, 1, &inst.composite_set, 0,
                                nullptr);
        vkCmdDraw(cmd, 3, 1, 0, 0);
    }
    vkCmdEndRenderPass(cmd);  // colour -> TRANSFER_SRC_OPTIMAL, ordered by the subpass dependency

    // 6. Read back the composite and (for --probe) each traced hw_depth and the host-lighting
    //    factors, which go from the fragment shaders' reads to TRANSFER_SRC_OPTIMAL first; then
    //    make the copies host-visible.
    barriers.clear();
    barriers.push_back(image_barrier(o.light.image, VK_IMAGE_LAYOUT_GENERAL, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL,
                                     VK_ACCESS_SHADER_READ_BIT, VK_ACCESS_TRANSFER_READ_BIT));
    for (const Instance& inst : o.instances)
        barriers.push_back(image_barrier(inst.hw_depth.image, VK_IMAGE_LAYOUT_GENERAL,
                                         VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, VK_ACCESS_SHADER_READ_BIT,
                                         VK_ACCESS_TRANSFER_READ_BIT));
    vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_FRAGMENT_SHADER_BIT, VK_PIPELINE_STAGE_TRANSFER_BIT, 0, 0, nullptr, 0,
                         nullptr, std::uint32_t(barriers.size()), barriers.data());
    VkBufferImageCopy copy{};
    copy.imageSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1};
    copy.imageExtent = {w, h, 1};
    vkCmdCopyImageToBuffer(cmd, o.colour.image, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, o.readback.buffer, 1, &copy);
    for (std::size_t k = 0; k < o.instances.size(); ++k) {
        copy.bufferOffset = VkDeviceSize(w) * h * 4 * (1 + k);
        vkCmdCopyImageToBuffer(cmd, o.instances[k].hw_depth.image, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL,
                               o.readback.buffer, 1, &copy);
    }
    copy.bufferOffset = VkDeviceSize(w) * h * 4 * (1 + o.instances.size());
    vkCmdCopyImageToBuffer(cmd, o.light.image, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, o.readback.buffer, 1, &copy);
    VkBufferMemoryBarrier to_host{};
    to_host.sType = VK_STRUCTURE_TYPE_BUFFER_MEMORY_BARRIER;
    to_host.srcAccessMask = VK_ACCESS_TRANSFER_WRITE_BIT;
    to_host.dstAccessMask = VK_ACCESS_HOST_READ_BIT;
    to_host.srcQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED;
    to_host.dstQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED;
    to_host.buffer = o.readback.buffer;
    to_host.size = VK_WHOLE_SIZE;
    vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_PIPELINE_STAGE_HOST_BIT, 0, 0, nullptr, 1, &to_host, 0,
                         nullptr);
    return vk(vkEndCommandBuffer(cmd), "vkEndCommandBuffer");
}

// Runs the whole program on an already created host device; `o` and `context` are left
// for main to tear down in order. `report` receives the --probe JSON (without its end).
Result<void> run(const Options& opt, Host& host, Objects& o, std::unique_ptr<vkadf::Context>& context,
                 std::unique_ptr<vkadf::Tracer>& tracer, std::unique_ptr<vkadf::HostLighting>& lighting,
                 std::string& report) {
    const std::uint32_t w = std::uint32_t(opt.size.x), h = std::uint32_t(opt.size.y);

    // Lend the device to vkadf.
    vkadf::ContextCreateInfo info;
    info.instance = host.instance;
    info.physical_device = host.gpu;
    info.device = host.device;
    info.queue_family = host.family;
    info.queue = host.queue;
    info.api_version = VK_API_VERSION_1_2;  // what Host::create made the instance with
    info.write_without_format = host.write_without_format;
    auto created = vkadf::Context::create(info);
    if (!created) return created.error();
    context = std::move(created.value());
    auto made_tracer = vkadf::Tracer::create(*context);
    if (!made_tracer) return made_tracer.error();
    tracer = std::move(made_tracer.value());
    auto made_lighting = vkadf::HostLighting::create(*context);
    if (!made_lighting) return made_lighting.error();
    lighting = std::move(made_lighting.value());

    // The ADFs, in one upload; a single ADF is placed twice (two instances of it).
    for (const std::string& path : opt.inputs) {
        auto adf = load_or_build(path, opt.build);
        if (!adf) return Error{path + ": " + adf.message()};
        o.adfs.push_back(std::move(adf.value()));
    }
    auto gpu = vkadf::upload_adfs(*context, o.adfs);
    if (!gpu) return Error{"uploading the ADFs: " + gpu.message()};
    o.gpu = *gpu;
    const int copies = o.adfs.size() == 1 ? 2 : 1;
    for (std::size_t a = 0; a < o.adfs.size(); ++a)
        for (int c = 0; c < copies; ++c) {
            Instance inst;
            inst.adf = a;
            inst.model = instance_model(o.adfs[a], int(o.instances.size()));
            o.instances.push_back(inst);
        }

    // The host's images: tracer targets per instance, raster attachments, buffers.
    for (Instance& inst : o.instances) {
        auto colour =
            create_image(host, VK_FORMAT_R8G8B8A8_UNORM, VK_IMAGE_USAGE_STORAGE_BIT, VK_IMAGE_ASPECT_COLOR_BIT, w, h);
        if (!colour) return colour.error();
        inst.colour = *colour;
        auto hw = create_image(host, VK_FORMAT_R32_SFLOAT, VK_IMAGE_USAGE_STORAGE_BIT | VK_IMAGE_USAGE_TRANSFER_SRC_BIT,
                               VK_IMAGE_ASPECT_COLOR_BIT, w, h);
        if (!hw) return hw.error();
        inst.hw_depth = *hw;
        vkadf::TraceTargets targets;
        targets.colour = {inst.colour.view, VK_FORMAT_R8G8B8A8_UNORM};
        targets.hw_depth = {inst.hw_depth.view, VK_FORMAT_R32_SFLOAT};
        targets.width = w;
        targets.height = h;
        auto binding = tracer->bind(o.gpu, targets);
        if (!binding) return binding.error();
        inst.binding = *binding;
    }
    auto colour = create_image(host, VK_FORMAT_R8G8B8A8_UNORM,
                               VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT | VK_IMAGE_USAGE_TRANSFER_SRC_BIT,
                               VK_IMAGE_ASPECT_COLOR_BIT, w, h);
    if (!colour) return colour.error();
    o.colour = *colour;
    auto depth = create_image(host, VK_FORMAT_D32_SFLOAT,
                              VK_IMAGE_USAGE_DEPTH_STENCIL_ATTACHMENT_BIT | VK_IMAGE_USAGE_SAMPLED_BIT,
                              VK_IMAGE_ASPECT_DEPTH_BIT, w, h);
    if (!depth) return depth.error();
    o.depth = *depth;
    auto light =
        create_image(host, VK_FORMAT_R8G8B8A8_UNORM, VK_IMAGE_USAGE_STORAGE_BIT | VK_IMAGE_USAGE_TRANSFER_SRC_BIT,
                     VK_IMAGE_ASPECT_COLOR_BIT, w, h);
    if (!light) return light.error();
    o.light = *light;
    vkadf::HostLightingTargets lighting_targets;
    lighting_targets.width = w;
    lighting_targets.height = h;
    lighting_targets.depth = o.depth.view;
    lighting_targets.depth_layout = VK_IMAGE_LAYOUT_DEPTH_STENCIL_READ_ONLY_OPTIMAL;
    lighting_targets.output = {o.light.view, VK_FORMAT_R8G8B8A8_UNORM};
    auto lighting_binding = lighting->bind(o.gpu, lighting_targets, std::uint32_t(o.instances.size()));
    if (!lighting_binding) return lighting_binding.error();
    o.lighting_binding = *lighting_binding;
    const std::vector<Vertex> vertices = scene_vertices();
    auto vb = create_buffer(host, vertices.size() * sizeof(Vertex), VK_BUFFER_USAGE_VERTEX_BUFFER_BIT);
    if (!vb) return vb.error();
    o.vertices = *vb;
    std::memcpy(o.vertices.mapped, vertices.data(), vertices.size() * sizeof(Vertex));
    const VkDeviceSize plane_bytes = VkDeviceSize(w) * h * 4;
    auto rb = create_buffer(host, plane_bytes * (2 + o.instances.size()), VK_BUFFER_USAGE_TRANSFER_DST_BIT);
    if (!rb) return rb.error();
    o.readback = *rb;

    TRY(create_render_pass(host, o, w, h));
    TRY(create_depth_pass(host, o, w, h));
    TRY(create_pipelines(host, o, w, h));
    TRY(create_composite_sets(host, o));

    // The camera: one view and projection for the raster pass and the tracer.
    const View view = make_view(w, h);
    auto camera = vkadf::trace_camera(view.view, view.projection);
    if (!camera) return camera.error();

    VkCommandBufferAllocateInfo ai{};
    ai.sType = VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO;
    ai.commandPool = host.pool;
    ai.level = VK_COMMAND_BUFFER_LEVEL_PRIMARY;
    ai.commandBufferCount = 1;
    TRY(vk(vkAllocateCommandBuffers(host.device, &ai, &o.cmd), "vkAllocateCommandBuffers"));
    VkFenceCreateInfo fci{};
    fci.sType = VK_STRUCTURE_TYPE_FENCE_CREATE_INFO;
    TRY(vk(vkCreateFence(host.device, &fci, nullptr, &o.fence), "vkCreateFence"));
    TRY(record_frame(o, *tracer, *lighting, opt.host_lighting, view, *camera, w, h));
    VkSubmitInfo si{};
    si.sType = VK_STRUCTURE_TYPE_SUBMIT_INFO;
    si.commandBufferCount = 1;
    si.pCommandBuffers = &o.cmd;
    TRY(vk(vkQueueSubmit(host.queue, 1, &si, o.fence), "vkQueueSubmit"));
    TRY(vk(vkWaitForFences(host.device, 1, &o.fence, VK_TRUE, UINT64_MAX), "vkWaitForFences"));

    const auto* bytes = static_cast<const std::uint8_t*>(o.readback.mapped);
    std::vector<std::uint8_t> rgba(bytes, bytes + plane_bytes);
    TRY(vkadf::write_png(opt.out, int(w), int(h), rgba));
    if (opt.probe) {
        std::vector<std::vector<float>> hw_depths(o.instances.size(), std::vector<float>(std::size_t(w) * h));
        for (std::size_t k = 0; k < hw_depths.size(); ++k)
            std::memcpy(hw_depths[k].data(), bytes + plane_bytes * (1 + k), plane_bytes);
        report = probe_report(view, w, h, rgba, hw_depths);
        // The host lighting's factors over the host's pixels (those the pre-pass drew).
        const std::uint8_t* light_bytes = bytes + plane_bytes * (1 + o.instances.size());
        std::size_t shadowed = 0, occluded = 0;
        for (std::size_t p = 0; p < std::size_t(w) * h; ++p) {
            shadowed += light_bytes[4 * p] < 128;
            occluded += light_bytes[4 * p + 1] < 200;
        }
        report += ", \"host_lighting\": {\"on\": " + std::string(opt.host_lighting ? "true" : "false") +
                  ", \"shadowed_pixels\": " + std::to_string(shadowed) +
                  ", \"occluded_pixels\": " + std::to_string(occluded) + "}";
    }
    return vkadf::success();
}

// vkadf's objects first (bindings, tracer, ADFs, then the Context), then the host's own.
void teardown(Host& host, Objects& o, std::unique_ptr<vkadf::Context>& context, std::unique_ptr<vkadf::Tracer>& tracer,
              std::unique_ptr<vkadf::HostLighting>& lighting) {
    if (host.device) vkDeviceWaitIdle(host.device);
    for (Instance& inst : o.instances)
        if (tracer) tracer->unbind(inst.binding);
    if (lighting) lighting->unbind(o.lighting_binding);
    tracer.reset();
    lighting.reset();
    if (context) vkadf::destroy_gpu_adf(*context, o.gpu);
    context.reset();
    if (host.device) {
        for (Instance& inst : o.instances) {
            destroy(host, inst.colour);
            destroy(host, inst.hw_depth);
        }
        destroy(host, o.colour);
        destroy(host, o.depth);
        destroy(host, o.light);
        destroy(host, o.vertices);
        destroy(host, o.readback);
        vkDestroyFence(host.device, o.fence, nullptr);
        vkDestroyPipeline(host.device, o.raster, nullptr);
        vkDestroyPipeline(host.device, o.composite, nullptr);
        vkDestroyPipeline(host.device, o.depth_only, nullptr);
        vkDestroyPipelineLayout(host.device, o.raster_layout, nullptr);
        vkDestroyPipelineLayout(host.device, o.composite_layout, nullptr);
        vkDestroyDescriptorPool(host.device, o.descriptor_pool, nullptr);  // frees the sets
        vkDestroyDescriptorSetLayout(host.device, o.composite_set_layout, nullptr);
        vkDestroyDescriptorSetLayout(host.device, o.raster_set_layout, nullptr);
        vkDestroyFramebuffer(host.device, o.framebuffer, nullptr);
        vkDestroyFramebuffer(host.device, o.depth_framebuffer, nullptr);
        vkDestroyRenderPass(host.device, o.render_pass, nullptr);
        vkDestroyRenderPass(host.device, o.depth_pass, nullptr);
        // o.cmd goes with the command pool
    }
    host.destroy();
}

}  // namespace

int main(int argc, char** argv) {
    Options options;
    if (std::optional<int> status = parse(argc, argv, options)) return *status;
    Host host;
    Objects objects;
    std::unique_ptr<vkadf::Context> context;
    std::unique_ptr<vkadf::Tracer> tracer;
    std::unique_ptr<vkadf::HostLighting> lighting;
    std::string report;
    Result<void> status = host.create(options.validation);
    if (status) status = run(options, host, objects, context, tracer, lighting, report);
    teardown(host, objects, context, tracer, lighting);  // validation may still speak here
    if (!status) {
        std::fprintf(stderr, "vkadf-embed: %s\n", status.message().c_str());
        return 1;
    }
    if (options.probe) std::printf("%s, \"validation_messages\": %zu}\n", report.c_str(), host.messages.size());
    if (!host.messages.empty()) {
        std::fprintf(stderr, "vkadf-embed: the validation layer reported %zu message(s) (above)\n",
                     host.messages.size());
        return 1;
    }
    return 0;
}
