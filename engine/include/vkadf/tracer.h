// The sphere tracer: records a compute dispatch that renders an uploaded ADF into images the
// host owns (the offscreen renderer built on it is vkadf/offscreen.h).
//
// Synchronisation contract of Tracer::record (checked by the validation layer in the tests):
//  - before: every target image is in VK_IMAGE_LAYOUT_GENERAL and earlier accesses to it have
//    been made available to VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT / VK_ACCESS_SHADER_WRITE_BIT
//    by the host's own barrier; the GpuAdf is as upload_adf() left it (or as the submission of
//    record_upload_adf's commands left it, earlier on the same queue). The command buffer is
//    from the context's queue family (the ADF's buffers are EXCLUSIVE to it).
//  - during: record() first writes the frame's tile list, instance records and instance BVH into
//    the binding's own buffers (vkCmdUpdateBuffer, so the command buffer must be outside a render
//    pass, as dispatches are), between an execution barrier COMPUTE_SHADER -> TRANSFER and a
//    TRANSFER_WRITE -> SHADER_READ barrier on those buffers. Then two vkCmdDispatch (more only for lists longer
//    than maxComputeWorkGroupCount[0]) write the targets (storage-image writes only) and read
//    the ADF: the first traces the tiles whose rays can reach a part of the ADF that can hold
//    the surface, the second writes misses to the others. Between dispatches record() inserts
//    COMPUTE_SHADER / SHADER_WRITE memory barriers. It changes no layout. With
//    TraceOptions::timestamp_pool set it also writes kTraceTimestamps timestamps there.
//  - after: the host inserts a barrier from COMPUTE_SHADER / SHADER_WRITE to whatever reads
//    the images next.
// record() compiles nothing and allocates nothing on the device: the pipelines are made by
// Tracer::create, prepare() and bind(), and the descriptor set by bind().
//
// Replayable frames (a binding made with Recording::replayable): record_replayable() records
// the same two dispatches once, as vkCmdDispatchIndirect, reading the camera, the instances and
// the tile list from the binding's host-visible buffers; write_frame() fills those from the CPU
// before each submission of that command buffer. With TraceOptions::cull_tiles_on_gpu a
// one-workgroup compute pass recorded before them writes the tile list, the indirect
// commands and the frame buffer's traced-tile count instead. Its contract:
//  - before: as record()'s; and the previous submission that read the binding has completed
//    (the host's fence) before write_frame() rewrites it: one binding per frame in flight.
//  - during: no buffer update; the dispatches read the frame buffer (uniform), the tile list,
//    instance and BVH texel buffers (host writes are made visible by vkQueueSubmit itself) and
//    the indirect commands (DRAW_INDIRECT / INDIRECT_COMMAND_READ), with the same barriers
//    between the dispatches as record(). GPU culling first: an execution barrier
//    COMPUTE_SHADER | DRAW_INDIRECT -> COMPUTE_SHADER (the previous replay's reads), the culling
//    dispatch (storage writes to the tile list, indirect and frame buffers), then a barrier
//    SHADER_WRITE -> INDIRECT_COMMAND_READ | SHADER_READ | UNIFORM_READ (COMPUTE_SHADER ->
//    DRAW_INDIRECT | COMPUTE_SHADER).
//  - after: as record()'s.
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include <glm/glm.hpp>
#include <vulkan/vulkan.h>

#include "vkadf/camera.h"
#include "vkadf/gpu.h"

namespace vkadf {

// occlusion and shadow write the shading's ambient-occlusion and soft-shadow factors as grey
// values (1 = open / lit, 0 = enclosed / in shadow; not sRGB-encoded; misses 0 with alpha 0),
// whatever soft_shadows and ambient_occlusion say; like them, they need the effects pipelines.
enum class View : std::uint32_t {
    shaded = 0,
    normals = 1,
    level_heatmap = 2,
    steps_heatmap = 3,
    occlusion = 4,
    shadow = 5
};
enum class ColourEncoding : std::uint32_t { srgb = 0, linear = 1 };

// Most sphere-tracing steps per ray: the statistics target counts them in 16 bits.
inline constexpr std::uint32_t kMaxTraceSteps = 65535;

struct TraceOptions {
    View view = View::shaded;
    std::uint32_t max_steps = 256;  // sphere-tracing steps per ray, 1..kMaxTraceSteps
    float hit_epsilon = 2e-5f;      // surface threshold, relative to the root side
    float step_scale = 1.0f;        // (0, 1]: under-relaxation of each step
    bool depth = true;              // write the depth target
    bool normal = true;             // write the normal target
    bool stats = false;             // write steps | cells << 16 per pixel
    bool hw_depth = false;          // write clip z / clip w of the hit
    bool instance = false;          // write the hit instance's id
    // Colour values: sRGB-encoded, for a UNORM target shown as it is (the host's sRGB swapchain
    // image through a UNORM view, or a file); or linear, for a host that blends or tone-maps.
    ColourEncoding colour_encoding = ColourEncoding::srgb;
    bool transparent_misses = false;  // alpha 0 where the ray misses (overlays), else 1
    // Shading that only a distance field gives cheaply, traced through the same ADF (shaded
    // view only): soft shadows of the key light, and ambient occlusion.
    bool soft_shadows = false;
    bool ambient_occlusion = false;
    // Trace only the 8x8 tiles whose rays can reach a part of the ADF that can hold the surface
    // (its occupied level-5 cells, projected); the others are written as misses at a fraction
    // of the cost. Off: one dispatch traces every tile (the same image, bit for bit).
    bool cull_tiles = true;
    // Replayable frames (record_replayable, write_frame): cull the tiles on the GPU, in a pass
    // recorded before the trace dispatches that tests each instance's world box (the BVH) against
    // the frame's camera, so that write_frame() writes only the camera, the instance records and
    // the BVH. Off (the default): write_frame() plans the tile list on the CPU, which for scenes
    // of at most 4096 occupied cells projects each cell (tighter than the boxes: a single bunny
    // traces 1012 tiles of 4096 at 512x512 against the boxes' 2500), and which on lavapipe costs
    // less than the pass (docs/performance-log.md, "GPU tile culling"). Both trace every tile the
    // CPU's culling would (the same image, bit for bit); give record_replayable() and
    // write_frame() the same value. Ignored by record().
    bool cull_tiles_on_gpu = false;
    // Cross the clear leaves whole (shaders/layout.h: surface leaves whose reconstruction stays
    // above the build's max error, so that they hold no hit while hit_epsilon is at most that).
    // Off: they are sphere-traced like any surface leaf (the same hits, for measuring the saving).
    bool cross_clear_leaves = true;
    // Optional per-stage GPU timestamps, for profiling: record() writes kTraceTimestamps
    // timestamps (vkCmdWriteTimestamp, BOTTOM_OF_PIPE) into this pool from first_timestamp
    // on: before the tile-list update, after it, after the traced tiles, after the misses
    // (record_replayable(): the update is the GPU culling pass, if any).
    // The host resets those queries first and reads them after the submit.
    VkQueryPool timestamp_pool = VK_NULL_HANDLE;
    std::uint32_t first_timestamp = 0;
};
inline constexpr std::uint32_t kTraceTimestamps = 4;
Result<void> validate(const TraceOptions& options);

// One storage-image view of the host's and the format it was created with (Vulkan cannot be
// asked a view's format, and writing a view of another format than the shader's is undefined
// behaviour, so bind() checks what it is told).
struct TraceTarget {
    VkImageView view = VK_NULL_HANDLE;
    VkFormat format = VK_FORMAT_UNDEFINED;
};

// The host's images, all at least width x height (vkadf cannot ask Vulkan a view's extent: a
// smaller image is undefined behaviour, as it is for any dispatch), in VK_IMAGE_LAYOUT_GENERAL:
//  - colour (required): R8G8B8A8_UNORM; with Context::write_without_format() also
//    B8G8R8A8_UNORM (swapchains), A2B10G10R10_UNORM_PACK32 and R16G16B16A16_SFLOAT (HDR). The
//    values are sRGB-encoded or linear (TraceOptions::colour_encoding); alpha 1, or 0 on a miss
//    (TraceOptions::transparent_misses).
//  - depth R32_SFLOAT: t along the unit world ray, +inf on a miss.
//  - normal R32G32B32A32_SFLOAT: unit world normal, w = 1 on a hit.
//  - stats R32_UINT: steps | cells << 16.
//  - hw_depth R32_SFLOAT: clip z / clip w of the hit under TraceCamera::view_projection, 1 on a
//    miss, for depth-testing the host's own geometry.
//  - instance R32_UINT: TraceInstance::id of the hit instance (INSTANCE_MISS on a miss) in the
//    low 24 bits, the number of instances the ray entered (up to 255) above them
//    (instance_target_id() / instance_target_visits() in shaders/layout.h).
// An output whose view is null is bound to a 1x1 placeholder and must be switched off in
// TraceOptions.
struct TraceTargets {
    std::uint32_t width = 0;
    std::uint32_t height = 0;
    TraceTarget colour;
    TraceTarget depth;
    TraceTarget normal;
    TraceTarget stats;
    TraceTarget hw_depth;
    TraceTarget instance;
};
// The colour formats the tracer can write on this context, R8G8B8A8_UNORM first.
std::vector<VkFormat> trace_colour_formats(const Context& context);

// How pixels become rays, in world space: the ray of pixel (i, j) has direction
// normalize(forward + x right + y up) with x = 2(i+0.5)/W - 1, y = 1 - 2(j+0.5)/H.
struct TraceCamera {
    glm::vec3 eye{0.0f};
    glm::vec3 forward{0.0f, 0.0f, -1.0f};
    glm::vec3 right{1.0f, 0.0f, 0.0f};
    glm::vec3 up{0.0f, 1.0f, 0.0f};
    glm::mat4 view_projection{1.0f};  // for the hw_depth output
};
// The convention's camera (orbit or look-at form) for a width x height image.
TraceCamera trace_camera(const Camera& camera, std::uint32_t width, std::uint32_t height);
// The host's own matrices, Vulkan conventions (right-handed view, clip y pointing down,
// depth 0..1, as glm::perspective with GLM_FORCE_DEPTH_ZERO_TO_ONE and proj[1][1] *= -1).
// Any perspective projection works, off-centre included.
Result<TraceCamera> trace_camera(const glm::mat4& view, const glm::mat4& projection);

// What a set of pipelines is compiled for: the ADF's reconstruction, gradient format and corner
// path, the colour target's format, and whether soft shadows and ambient occlusion are compiled in.
// replayable: the variant of record_replayable(), which reads its frame from buffers.
struct TraceKind {
    Mode mode = Mode::pseudo_tricubic;
    Gradients gradients = Gradients::oct16;
    VkFormat colour_format = VK_FORMAT_R8G8B8A8_UNORM;
    bool effects = false;
    CornerPath corners = CornerPath::hash;
    bool replayable = false;
    bool operator==(const TraceKind&) const = default;
};
TraceKind trace_kind(const GpuAdf& adf, VkFormat colour_format = VK_FORMAT_R8G8B8A8_UNORM, bool effects = false,
                     bool replayable = false);
// Whether a frame with these options needs the kind with effects (shadows, occlusion, or their views).
bool needs_effects(const TraceOptions& options);

// A descriptor set tying one GpuAdf to one set of targets, and the small buffers record() writes
// the frame's tile list and instances to; make one per swapchain image (or frame in flight) and ADF, and give
// it back with Tracer::unbind (the Tracer frees any left when it goes).
// Recording::replayable makes the binding's frame data host-visible, for record_replayable().
enum class Recording : std::uint32_t { every_frame = 0, replayable = 1 };
struct TraceBinding {
    VkDescriptorSet set = VK_NULL_HANDLE;
    GpuBuffer tiles;      // one uint per 8x8 tile of the targets, written by record()
    GpuBuffer instances;  // the instance records and
    GpuBuffer bvh;        // the BVH of their bounds (shaders/layout.h, "Scenes"), written by record()
    GpuBuffer frame;      // replayable: the frame's parameters (layout.h, TraceFrame)
    GpuBuffer indirect;   // replayable: the two dispatches' VkDispatchIndirectCommand
    Recording recording = Recording::every_frame;
    std::vector<GpuImage> placeholders;  // 1x1 stand-ins for the targets not given
    std::uint32_t max_instances = 1;
    TraceKind kind;  // of the ADF and the colour target (effects: false)
    std::uint32_t width = 0, height = 0;
    bool has_depth = false, has_normal = false, has_stats = false, has_hw_depth = false, has_instance = false;
    std::uint64_t upload_id = 0;  // the GpuAdf it was made for
};

// One placement of an ADF of a GpuAdf. Moving instances changes only what record() writes for
// the frame, never an ADF.
struct TraceInstance {
    std::uint32_t adf = 0;  // index into GpuAdf::adfs
    // The ADF's space (the units of the mesh it was built from) -> world. Any invertible affine
    // map: a similarity (rotation, translation, uniform scale) is traced and shaded in the ADF's
    // root units; any other (non-uniform scale, shear, mirror) is traced there exactly as well
    // (an affine map keeps rays straight, and the trace needs distances along its own ray
    // only), and shaded in world space with the inverse transpose for its normals.
    glm::dmat4 transform{1.0};
    std::uint32_t id = 0;    // written to the instance target; below INSTANCE_MISS
    glm::vec3 colour{1.0f};  // multiplies the shaded colour
};

struct TracerCreateInfo {
    // Compiled by create(), so that nothing compiles later (compiling a kind can take a
    // noticeable time, depending on the driver; docs/embedding.md section 3).
    std::vector<TraceKind> prepare;
    // The host's descriptor pool to allocate bindings from, made with
    // VK_DESCRIPTOR_POOL_CREATE_FREE_DESCRIPTOR_SET_BIT (unbind frees sets), with room for
    // trace_descriptor_pool_sizes(max_bindings). Null: the tracer makes its own of that size.
    VkDescriptorPool descriptor_pool = VK_NULL_HANDLE;
    // Bindings alive at once, at most: bind() refuses the next one (drivers need not report a
    // full pool; some hand out sets past the pool's size).
    std::uint32_t max_bindings = 64;  // 1..65536
};
// The descriptors `bindings` trace bindings take, for a host-made pool (plus maxSets = bindings).
std::vector<VkDescriptorPoolSize> trace_descriptor_pool_sizes(std::uint32_t bindings);

class Tracer {
public:
    static Result<std::unique_ptr<Tracer>> create(Context& context, const TracerCreateInfo& info = {});
    ~Tracer();
    Tracer(const Tracer&) = delete;
    Tracer& operator=(const Tracer&) = delete;

    // Compiles the pipelines of a kind (the traced tiles' and the missed tiles'), if not yet made.
    // The colour format must be one of trace_colour_formats(context).
    Result<void> prepare(const TraceKind& kind);
    bool prepared(const TraceKind& kind) const;
    std::size_t pipeline_count() const;  // pipelines made so far

    // Checks the targets' formats and prepares the binding's kind (effects off) if needed.
    // max_instances: the most instances record() may be given with this binding. A replayable
    // binding is for record_replayable() and write_frame() only; its targets' tile count must fit
    // one dispatch (maxComputeWorkGroupCount[0]).
    Result<TraceBinding> bind(const GpuAdf& adf, const TraceTargets& targets, std::uint32_t max_instances = 1,
                              Recording recording = Recording::every_frame);
    void unbind(TraceBinding& binding);
    std::uint32_t live_bindings() const;

    // Records the dispatch (see the synchronisation contract above): every pixel gets the
    // nearest hit over all instances. Soft shadows and ambient occlusion, traced through the hit
    // instance's ADF, need the binding's kind prepared with effects. Compiles nothing: a kind
    // that is not prepared is an error.
    Result<void> record(VkCommandBuffer cmd, const TraceBinding& binding, const GpuAdf& adf, const TraceCamera& camera,
                        const TraceOptions& options, std::span<const TraceInstance> instances) const;
    // One instance of the GpuAdf's first ADF, placed by `model`.
    Result<void> record(VkCommandBuffer cmd, const TraceBinding& binding, const GpuAdf& adf, const TraceCamera& camera,
                        const TraceOptions& options, const glm::mat4& model = glm::mat4(1.0f)) const;
    Result<void> record(VkCommandBuffer cmd, const TraceBinding& binding, const GpuAdf& adf, const Camera& camera,
                        const TraceOptions& options) const;

    // A frame recorded once and replayed (see the contract above): record_replayable() records
    // the dispatches of a replayable binding for frames with these options (its pipelines:
    // prepare(trace_kind(adf, format, needs_effects(options), true)), the binding's kind with
    // effects off); write_frame() then sets each frame's camera and instances before its
    // submission, with options that need the same pipelines (culling, views, outputs may change).
    // The image is the one record() gives for the same camera, options and instances, bit for
    // bit. The tile list is made on the GPU by the recorded culling pass
    // (TraceOptions::cull_tiles_on_gpu, which record_replayable() and write_frame() must agree
    // on), or on the CPU by write_frame(); culling on or off may change from frame to frame.
    Result<void> record_replayable(VkCommandBuffer cmd, const TraceBinding& binding, const GpuAdf& adf,
                                   const TraceOptions& options) const;
    Result<void> write_frame(const TraceBinding& binding, const GpuAdf& adf, const TraceCamera& camera,
                             const TraceOptions& options, std::span<const TraceInstance> instances) const;

    struct Impl;

private:
    explicit Tracer(std::unique_ptr<Impl> impl);
    std::unique_ptr<Impl> impl_;
};

// Largest image side the tracer and the offscreen renderer accept.
inline constexpr std::uint32_t kMaxImageSide = 16384;

}  // namespace vkadf
