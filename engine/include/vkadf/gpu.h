// Stage 5 of the pipeline: the ADF on a Vulkan device and the compute sphere tracer.
//
// Embedding follows the model of Dear ImGui's Vulkan backend: fill a ContextCreateInfo with
// the host's instance, physical device, device and queue (or leave them null and vkadf creates
// its own), upload ADFs to resources the caller owns, then record the trace dispatch into the
// host's command buffer (vkadf/tracer.h). vkadf never destroys what it borrowed and keeps no
// global state. docs/embedding.md lists everything vkadf creates on a borrowed device.
//
// Threads: a Context, like the Vulkan objects it wraps, is externally synchronized. Calls that
// submit through it (upload_adf, and the Tracer's and OffscreenRenderer's set-up) must not run on
// two threads at once, nor while another thread submits to the same VkQueue. Recording
// (record_upload_adf, Tracer::record) submits nothing and may run on several threads at once,
// each into its own command buffer.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include <vulkan/vulkan.h>

#include "vkadf/adf.h"
#include "vkadf/result.h"

namespace vkadf {

// The Vulkan version vkadf needs of the instance and the device (SPIR-V 1.5 shaders).
inline constexpr std::uint32_t kRequiredVulkanVersion = VK_API_VERSION_1_2;

struct ContextCreateInfo {
    // --- Own mode (instance == VK_NULL_HANDLE): vkadf creates instance, device and queue.
    bool validation = false;                       // VK_LAYER_KHRONOS_validation with synchronization validation;
                                                   // creation fails with a clear error if the layer is missing
    std::vector<const char*> instance_extensions;  // e.g. glfwGetRequiredInstanceExtensions
    std::vector<const char*> device_extensions;    // e.g. VK_KHR_swapchain
    // Picks the first device whose name contains this (empty: prefer discrete GPUs).
    std::string device_name;

    // --- Borrowed mode: all of instance, physical_device, device, queue set by the host.
    VkInstance instance = VK_NULL_HANDLE;
    VkPhysicalDevice physical_device = VK_NULL_HANDLE;
    VkDevice device = VK_NULL_HANDLE;
    std::uint32_t queue_family = 0;  // must support compute
    VkQueue queue = VK_NULL_HANDLE;
    // The VkApplicationInfo::apiVersion the host created its instance with (Vulkan cannot be
    // asked for it afterwards): at least kRequiredVulkanVersion, like the device's version.
    std::uint32_t api_version = 0;
    // Whether the host enabled VkPhysicalDeviceFeatures::shaderStorageImageWriteWithoutFormat on
    // its device: it lets the tracer write colour targets of other formats than R8G8B8A8_UNORM
    // (tracer.h). Own mode enables it wherever the device has it.
    bool write_without_format = false;
    VkPipelineCache pipeline_cache = VK_NULL_HANDLE;   // optional
    const VkAllocationCallbacks* allocator = nullptr;  // optional

    // Receives every validation message (own mode with validation on). Messages are also
    // counted; see Context::validation_messages().
    std::function<void(const std::string&)> on_validation_message;
};

class Context {
public:
    static Result<std::unique_ptr<Context>> create(const ContextCreateInfo& info);
    ~Context();  // destroys only what it created
    Context(const Context&) = delete;
    Context& operator=(const Context&) = delete;

    VkInstance instance() const { return instance_; }
    VkPhysicalDevice physical_device() const { return physical_device_; }
    VkDevice device() const { return device_; }
    VkQueue queue() const { return queue_; }
    std::uint32_t queue_family() const { return queue_family_; }
    VkPipelineCache pipeline_cache() const { return pipeline_cache_; }
    const VkAllocationCallbacks* allocator() const { return allocator_; }
    const VkPhysicalDeviceProperties& properties() const { return properties_; }
    std::string device_name() const { return properties_.deviceName; }
    bool owns_device() const { return owns_device_; }
    // shaderStorageImageWriteWithoutFormat is enabled (ContextCreateInfo::write_without_format).
    bool write_without_format() const { return write_without_format_; }
    // Valid bits of timestamps on queue_family() (0: the queue cannot write timestamps).
    std::uint32_t timestamp_valid_bits() const { return timestamp_valid_bits_; }

    // Validation messages seen so far (warnings and errors; info/verbose are ignored).
    std::size_t validation_message_count() const;
    std::vector<std::string> validation_messages() const;

    struct Internals;  // vkadf's own command pool, fence and message log (engine-internal)
    Internals& internals() const { return *internals_; }

private:
    Context();
    VkInstance instance_ = VK_NULL_HANDLE;
    VkPhysicalDevice physical_device_ = VK_NULL_HANDLE;
    VkDevice device_ = VK_NULL_HANDLE;
    VkQueue queue_ = VK_NULL_HANDLE;
    std::uint32_t queue_family_ = 0;
    std::uint32_t timestamp_valid_bits_ = 0;
    VkPipelineCache pipeline_cache_ = VK_NULL_HANDLE;
    const VkAllocationCallbacks* allocator_ = nullptr;
    VkPhysicalDeviceProperties properties_{};
    bool owns_instance_ = false;
    bool owns_device_ = false;
    bool write_without_format_ = false;
    std::unique_ptr<Internals> internals_;
};

// A buffer or image with its own memory (one allocation each: ADFs are few and large).
struct GpuBuffer {
    VkBuffer buffer = VK_NULL_HANDLE;
    VkDeviceMemory memory = VK_NULL_HANDLE;
    VkDeviceSize size = 0;
    VkBufferView view = VK_NULL_HANDLE;  // the whole buffer, for texel buffers (else null)
};
struct GpuImage {
    VkImage image = VK_NULL_HANDLE;
    VkDeviceMemory memory = VK_NULL_HANDLE;
    VkImageView view = VK_NULL_HANDLE;
    VkFormat format = VK_FORMAT_UNDEFINED;
    VkExtent3D extent{0, 0, 0};
    VkDeviceSize bytes = 0;  // size of its memory
};

// Where a GpuAdf keeps its corner samples (shaders/layout.h): a perfect hash of corner
// positions in a texel buffer (hash: the smallest, and the fastest on CPU devices, whose texel
// gathers pay for every fetch alike), or bricks of the corners of each internal node's children in
// a 3D image (image: 8 independent fetches from one small block per cell, which GPU texture
// caches serve well; about 2x the hash's corner bytes, 3x for tricubic: docs/benchmarks.md).
enum class CornerPath : std::uint32_t { hash = 0, image = 1 };
const char* to_string(CornerPath path);
// "hash" or "image"; an error naming both otherwise.
Result<CornerPath> parse_corner_path(const std::string& text);
// The device's own choice: image on discrete and integrated GPUs, hash on CPU (and other)
// devices (VkPhysicalDeviceType).
CornerPath preferred_corner_path(VkPhysicalDeviceType type);

// What the tracer needs to know of one ADF on the device, besides its buffers.
struct GpuAdfInfo {
    std::uint32_t max_level = 0;
    glm::dvec3 root_min{0.0};
    double root_size = 1.0;
    glm::vec3 bbox_min{0.0f}, bbox_max{0.0f};
    // Where it starts in the three buffers (shaders/layout.h, "Scenes"), in their texels; on
    // the image path corner_base is its first brick.
    std::uint32_t node_base = 0, bucket_base = 0, corner_base = 0;
    // The cells of level 5 (a 32^3 grid over the root cube) that can hold the surface, as
    // x | y << 8 | z << 16: the tracer traces only the image tiles that can see one of them.
    std::vector<std::uint32_t> occupied_cells;
    // The box of those cells, in root units: every hit of a ray lies inside it.
    glm::dvec3 occupied_min{0.0}, occupied_max{0.0};
};

// One or more ADFs on the device, of one reconstruction mode and gradient format, in one set of
// buffers, so that one dispatch can trace instances of any of them. The caller owns it and frees
// it with destroy_gpu_adf() before the context goes. The three buffers are uniform texel buffers,
// each with its view (formats and contents in shaders/layout.h), EXCLUSIVE to the context's queue
// family: record traces of it on that family's queues.
struct GpuAdf {
    Mode mode = Mode::pseudo_tricubic;
    Gradients gradients = Gradients::oct16;
    CornerPath corner_path = CornerPath::hash;
    GpuBuffer nodes;    // headers, entry grids and internal nodes (shaders/layout.h)
    GpuBuffer buckets;  // seeds of the corner hashes (image path: a 4-byte stand-in)
    GpuBuffer corners;  // the corner samples, by hash slot (image path: a 4-byte stand-in)
    // The corner bricks of all its ADFs, sampled, in SHADER_READ_ONLY_OPTIMAL (hash path: a
    // 1x1x1 stand-in).
    GpuImage corner_image;
    std::vector<GpuAdfInfo> adfs;  // in upload order
    // Unique per upload on its context (Vulkan may hand out the same handle values again
    // after a destroy): what a TraceBinding is checked against.
    std::uint64_t upload_id = 0;
    // The bytes of the corner samples as the path stores them: hash seeds and slots, or the
    // brick image's texels.
    VkDeviceSize corner_bytes() const {
        return corner_path == CornerPath::image ? corner_image_texel_bytes : buckets.size + corners.size;
    }
    VkDeviceSize bytes() const { return nodes.size + corner_bytes(); }
    VkDeviceSize corner_image_texel_bytes = 0;  // the brick image's texels, packed (image path)
};
// Validates the ADFs (validate(const Adf&)) first: nothing is created for an invalid one, nor for
// ADFs of different modes or gradient formats. Submits the copy to the context's queue and waits
// for it: when it returns the buffers are visible to compute shaders of later submissions.
// Without a corner path, the device's own (preferred_corner_path). The image path refuses ADFs
// whose bricks do not fit the device's maxImageDimension3D (ErrorKind::limit).
Result<GpuAdf> upload_adf(Context& context, const Adf& adf);
Result<GpuAdf> upload_adfs(Context& context, std::span<const Adf> adfs);
Result<GpuAdf> upload_adfs(Context& context, std::span<const Adf> adfs, CornerPath corner_path);
Result<GpuAdf> upload_adf(Context& context, const Adf& adf, CornerPath corner_path);
// preferred_corner_path of the context's device.
CornerPath preferred_corner_path(const Context& context);
void destroy_gpu_adf(Context& context, GpuAdf& adf);

// The upload without the wait, for a host that streams ADFs in while it renders: the copies are
// recorded into the host's command buffer (from the context's queue family, outside a render
// pass), followed by a barrier that makes them visible to compute-shader reads later in the
// same queue. The host submits it with its own fence or semaphore; once that submission has
// completed it calls finish_upload, which frees the staging memory. `adf` may be traced by
// commands recorded after these, in this or a later submission on the same queue.
struct PendingUpload {
    GpuAdf adf;
    GpuBuffer staging;  // host-visible; freed by finish_upload
};
Result<PendingUpload> record_upload_adf(Context& context, const Adf& adf, VkCommandBuffer cmd);
Result<PendingUpload> record_upload_adfs(Context& context, std::span<const Adf> adfs, VkCommandBuffer cmd);
Result<PendingUpload> record_upload_adfs(Context& context, std::span<const Adf> adfs, CornerPath corner_path,
                                         VkCommandBuffer cmd);
void finish_upload(Context& context, PendingUpload& upload);

}  // namespace vkadf
