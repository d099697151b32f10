#include "vkadf/tracer.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <tuple>
#include <utility>
#include <vector>

#include <glm/gtc/matrix_transform.hpp>

#include "format/gpu_layout.h"
#include "gpu/frame_plan.h"
#include "gpu/instance_buffers.h"
#include "gpu/pipeline.h"
#include "gpu/context_internal.h"
#include "gpu/resources.h"
#include "shaders/layout.h"
#include "cull_tiles_comp.h"
#include "trace_any_colour_comp.h"
#include "trace_comp.h"

namespace vkadf {

namespace L = layout;

// The tracer's shader modules (shaders/CMakeLists.txt): the colour target declared rgba8, or
// declared without a format for the other colour formats.
constexpr std::uint32_t kModuleRgba8 = 0, kModuleAnyColour = 1;

struct Tracer::Impl {
    Context* context = nullptr;
    ComputePipeline pipeline;
    ComputePipeline cull;  // cull_tiles.comp, with the trace set's layout (replayable frames)
    VkDescriptorPool pool = VK_NULL_HANDLE;
    bool owns_pool = false;
    std::uint32_t max_bindings = 0;
    // The bindings not yet unbound: freed with the tracer (their sets too, since a host's pool
    // outlives the tracer), so a binding a host forgets leaks nothing.
    struct Live {
        VkDescriptorSet set;
        GpuBuffer tiles, instances, bvh, frame, indirect;
        std::vector<GpuImage> placeholders;
        // Replayable bindings: where write_frame() writes, and whether the recorded
        // dispatches have effects compiled in (-1: not recorded yet).
        void *tiles_data = nullptr, *instances_data = nullptr, *bvh_data = nullptr, *frame_data = nullptr,
             *indirect_data = nullptr;
        int recorded_effects = -1;
        int recorded_gpu_cull = -1;  // whether the recorded frame culls on the GPU (-1: not recorded)
    };
    std::vector<Live> live;
    ~Impl() {
        if (!context) return;
        VkDevice device = context->device();
        for (Live& binding : live) {
            if (!owns_pool) vkFreeDescriptorSets(device, pool, 1, &binding.set);
            for (GpuBuffer* buffer :
                 {&binding.tiles, &binding.instances, &binding.bvh, &binding.frame, &binding.indirect})
                destroy_buffer(*context, *buffer);
            for (GpuImage& image : binding.placeholders) destroy_image(*context, image);
        }
        if (owns_pool && pool) vkDestroyDescriptorPool(device, pool, context->allocator());
        destroy_compute_pipeline(*context, cull);
        destroy_compute_pipeline(*context, pipeline);
    }
};

constexpr std::uint32_t kMaxBindingsLimit = 65536;
// VkDispatchIndirectCommand of the traced tiles at 0, of the misses at this offset.
constexpr VkDeviceSize kIndirectStride = L::INDIRECT_STRIDE_UINTS * sizeof(std::uint32_t);

Result<void> validate(const TraceOptions& options) {
    if (options.max_steps < 1 || options.max_steps > kMaxTraceSteps)
        return Error{"max steps must be in 1.." + std::to_string(kMaxTraceSteps)};
    if (!std::isfinite(options.hit_epsilon) || !(options.hit_epsilon > 0.0f) || options.hit_epsilon > 0.01f)
        return Error{"hit epsilon must be in (0, 0.01] of the root side"};
    if (!std::isfinite(options.step_scale) || !(options.step_scale > 0.0f) || options.step_scale > 1.0f)
        return Error{"step scale must be in (0, 1]"};
    if (std::uint32_t(options.view) > L::VIEW_SHADOW) return Error{"unknown view", ErrorKind::invalid_argument};
    if (std::uint32_t(options.colour_encoding) > std::uint32_t(ColourEncoding::linear))
        return Error{"unknown colour encoding", ErrorKind::invalid_argument};
    return success();
}

namespace {

const char* format_name(VkFormat format) {
    switch (format) {
        case VK_FORMAT_R8G8B8A8_UNORM: return "R8G8B8A8_UNORM";
        case VK_FORMAT_B8G8R8A8_UNORM: return "B8G8R8A8_UNORM";
        case VK_FORMAT_A2B10G10R10_UNORM_PACK32: return "A2B10G10R10_UNORM_PACK32";
        case VK_FORMAT_R16G16B16A16_SFLOAT: return "R16G16B16A16_SFLOAT";
        case VK_FORMAT_R32_SFLOAT: return "R32_SFLOAT";
        case VK_FORMAT_R32_UINT: return "R32_UINT";
        case VK_FORMAT_R32G32B32A32_SFLOAT: return "R32G32B32A32_SFLOAT";
        case VK_FORMAT_R8G8B8A8_SRGB: return "R8G8B8A8_SRGB";
        case VK_FORMAT_B8G8R8A8_SRGB: return "B8G8R8A8_SRGB";
        case VK_FORMAT_UNDEFINED: return "VK_FORMAT_UNDEFINED";
        default: return nullptr;
    }
}

std::string format_text(VkFormat format) {
    const char* name = format_name(format);
    return name ? name : "VkFormat " + std::to_string(int(format));
}

// The colour formats of the format-less module (layout.h: any format with storage support
// works through it; these are the ones hosts use, and the ones tested).
constexpr VkFormat kAnyColourFormats[] = {VK_FORMAT_B8G8R8A8_UNORM, VK_FORMAT_A2B10G10R10_UNORM_PACK32,
                                          VK_FORMAT_R16G16B16A16_SFLOAT};

bool storage_capable(const Context& context, VkFormat format) {
    VkFormatProperties properties{};
    vkGetPhysicalDeviceFormatProperties(context.physical_device(), format, &properties);
    return (properties.optimalTilingFeatures & VK_FORMAT_FEATURE_STORAGE_IMAGE_BIT) != 0;
}

// The module that writes `format`, or an error that says what the host can do instead.
Result<std::uint32_t> colour_module(const Context& context, VkFormat format) {
    if (format == VK_FORMAT_R8G8B8A8_UNORM) return kModuleRgba8;
    const bool known =
        std::find(std::begin(kAnyColourFormats), std::end(kAnyColourFormats), format) != std::end(kAnyColourFormats);
    if (format == VK_FORMAT_R8G8B8A8_SRGB || format == VK_FORMAT_B8G8R8A8_SRGB)
        return Error{"the colour target is " + format_text(format) +
                         ": sRGB formats cannot be storage images; give the tracer a UNORM view of the image "
                         "(VK_IMAGE_CREATE_MUTABLE_FORMAT_BIT) and keep TraceOptions::colour_encoding srgb",
                     ErrorKind::unsupported};
    if (!known)
        return Error{"the tracer cannot write a colour target of format " + format_text(format) +
                         "; it writes R8G8B8A8_UNORM, B8G8R8A8_UNORM, A2B10G10R10_UNORM_PACK32 or R16G16B16A16_SFLOAT",
                     ErrorKind::unsupported};
    if (!context.write_without_format())
        return Error{"a " + format_text(format) +
                         " colour target needs shaderStorageImageWriteWithoutFormat enabled on the device (and "
                         "ContextCreateInfo::write_without_format set); or trace into R8G8B8A8_UNORM and copy",
                     ErrorKind::unsupported};
    if (!storage_capable(context, format))
        return Error{"this device cannot use " + format_text(format) + " as a storage image; use R8G8B8A8_UNORM",
                     ErrorKind::unsupported};
    return kModuleAnyColour;
}

}  // namespace

std::vector<VkFormat> trace_colour_formats(const Context& context) {
    std::vector<VkFormat> formats{VK_FORMAT_R8G8B8A8_UNORM};
    for (VkFormat f : kAnyColourFormats)
        if (colour_module(context, f)) formats.push_back(f);
    return formats;
}

bool needs_effects(const TraceOptions& options) {
    return options.soft_shadows || options.ambient_occlusion || options.view == View::occlusion ||
           options.view == View::shadow;
}

TraceKind trace_kind(const GpuAdf& adf, VkFormat colour_format, bool effects, bool replayable) {
    return TraceKind{adf.mode, adf.gradients, colour_format, effects, adf.corner_path, replayable};
}

namespace {

// The descriptor set of a trace binding, by binding number (shaders/layout.h).
constexpr VkDescriptorType kTexel = VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER, kImage = VK_DESCRIPTOR_TYPE_STORAGE_IMAGE,
                           kSampled = VK_DESCRIPTOR_TYPE_SAMPLED_IMAGE, kUniform = VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER,
                           kStorage = VK_DESCRIPTOR_TYPE_STORAGE_BUFFER;
constexpr VkDescriptorType kTraceBindings[] = {kTexel,   kTexel,   kTexel,   kImage,   kImage,  kImage,
                                               kImage,   kImage,   kTexel,   kTexel,   kTexel,  kImage,
                                               kSampled, kUniform, kStorage, kStorage, kStorage};
constexpr std::uint32_t kTraceImages = 6, kTraceTexelBuffers = 6, kTraceSampledImages = 1, kTraceUniformBuffers = 1,
                        kTraceStorageBuffers = 3;  // the GPU culling's (replayable bindings only)

}  // namespace

std::vector<VkDescriptorPoolSize> trace_descriptor_pool_sizes(std::uint32_t bindings) {
    return {{kTexel, kTraceTexelBuffers * bindings},
            {kImage, kTraceImages * bindings},
            {kSampled, kTraceSampledImages * bindings},
            {kUniform, kTraceUniformBuffers * bindings},
            {kStorage, kTraceStorageBuffers * bindings}};
}

Tracer::Tracer(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Tracer::~Tracer() = default;

Result<std::unique_ptr<Tracer>> Tracer::create(Context& context, const TracerCreateInfo& info) {
    if (info.max_bindings < 1 || info.max_bindings > kMaxBindingsLimit)
        return Error{"TracerCreateInfo::max_bindings must be in 1.." + std::to_string(kMaxBindingsLimit),
                     ErrorKind::invalid_argument};
    const VkPhysicalDeviceLimits& limits = context.properties().limits;
    // Uniform texel buffers count as sampled images (the spec's minimum is 16, storage images 4).
    if (limits.maxPerStageDescriptorStorageImages < kTraceImages ||
        limits.maxPerStageDescriptorSampledImages < kTraceTexelBuffers + kTraceSampledImages)
        return Error{"the tracer needs " + std::to_string(kTraceImages) + " storage images and " +
                         std::to_string(kTraceTexelBuffers + kTraceSampledImages) +
                         " texel buffers and sampled images per shader stage; " + context.device_name() + " allows " +
                         std::to_string(limits.maxPerStageDescriptorStorageImages) + " and " +
                         std::to_string(limits.maxPerStageDescriptorSampledImages) +
                         " (maxPerStageDescriptorStorageImages, maxPerStageDescriptorSampledImages): pick another "
                         "device (ContextCreateInfo::device_name)",
                     ErrorKind::limit};
    auto impl = std::make_unique<Impl>();
    impl->context = &context;
    const std::vector<VkDescriptorType> bindings(std::begin(kTraceBindings), std::end(kTraceBindings));
    std::vector<SpirvModule> modules{{trace_comp_spirv, sizeof(trace_comp_spirv)}};
    // The format-less module uses StorageImageWriteWithoutFormat: create it only where that is on.
    if (context.write_without_format())
        modules.push_back({trace_any_colour_comp_spirv, sizeof(trace_any_colour_comp_spirv)});
    auto pipeline = create_compute_pipeline(context, modules, bindings, sizeof(L::TraceParams));
    if (!pipeline)
        return Error{"cannot create the tracer: " + pipeline.message(), pipeline.error().kind,
                     pipeline.error().vk_result};
    impl->pipeline = pipeline.value();
    // The culling pass binds the trace binding's own set: the same set and push constant layout.
    auto cull = create_compute_pipeline(context, {{cull_tiles_comp_spirv, sizeof(cull_tiles_comp_spirv)}}, bindings,
                                        sizeof(L::TraceParams));
    if (!cull)
        return Error{"cannot create the tile culling pipeline: " + cull.message(), cull.error().kind,
                     cull.error().vk_result};
    impl->cull = cull.value();
    if (Result<void> s = ensure_variant(context, impl->cull, 0, 0); !s)
        return Error{"cannot create the tile culling pipeline: " + s.message(), s.error().kind, s.error().vk_result};

    if (info.descriptor_pool) {
        impl->pool = info.descriptor_pool;
    } else {
        const std::vector<VkDescriptorPoolSize> sizes = trace_descriptor_pool_sizes(info.max_bindings);
        VkDescriptorPoolCreateInfo pool_info{};
        pool_info.sType = VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO;
        pool_info.flags = VK_DESCRIPTOR_POOL_CREATE_FREE_DESCRIPTOR_SET_BIT;
        pool_info.maxSets = info.max_bindings;
        pool_info.poolSizeCount = std::uint32_t(sizes.size());
        pool_info.pPoolSizes = sizes.data();
        if (Result<void> s =
                vk_check(vkCreateDescriptorPool(context.device(), &pool_info, context.allocator(), &impl->pool),
                         "vkCreateDescriptorPool (tracer)");
            !s)
            return s.error();
        impl->owns_pool = true;
    }
    impl->max_bindings = info.max_bindings;
    std::unique_ptr<Tracer> tracer(new Tracer(std::move(impl)));
    for (const TraceKind& kind : info.prepare)
        if (Result<void> s = tracer->prepare(kind); !s) return s.error();
    return tracer;
}

namespace {

// The spec-constant variant of a kind (pipeline.h), for the traced tiles or the missed ones.
std::uint32_t kind_variant(const TraceKind& kind, bool misses_only) {
    GpuAdf adf;
    adf.mode = kind.mode;
    adf.gradients = kind.gradients;
    adf.corner_path = kind.corners;
    return pipeline_variant(adf, kind.effects && !misses_only, misses_only, kind.replayable);
}

}  // namespace

Result<void> Tracer::prepare(const TraceKind& kind) {
    if (!is_known_mode(std::uint32_t(kind.mode)) || std::uint32_t(kind.gradients) > 1 ||
        std::uint32_t(kind.corners) > 1)
        return Error{"TraceKind: unknown reconstruction mode, gradient format or corner path",
                     ErrorKind::invalid_argument};
    auto module = colour_module(*impl_->context, kind.colour_format);
    if (!module) return module.error();
    for (bool misses_only : {false, true})
        if (Result<void> s = ensure_variant(*impl_->context, impl_->pipeline, *module, kind_variant(kind, misses_only));
            !s)
            return Error{"cannot create the tracer pipeline: " + s.message(), s.error().kind, s.error().vk_result};
    return success();
}

bool Tracer::prepared(const TraceKind& kind) const {
    auto module = colour_module(*impl_->context, kind.colour_format);
    if (!module || !is_known_mode(std::uint32_t(kind.mode)) || std::uint32_t(kind.gradients) > 1 ||
        std::uint32_t(kind.corners) > 1)
        return false;
    return impl_->pipeline.pipeline(*module, kind_variant(kind, false)) &&
           impl_->pipeline.pipeline(*module, kind_variant(kind, true));
}

std::size_t Tracer::pipeline_count() const { return impl_->pipeline.made(); }

std::uint32_t Tracer::live_bindings() const { return std::uint32_t(impl_->live.size()); }

Result<TraceBinding> Tracer::bind(const GpuAdf& adf, const TraceTargets& targets, std::uint32_t max_instances,
                                  Recording recording) {
    Context& context = *impl_->context;
    if (!adf.nodes.view || !adf.buckets.view || !adf.corners.view || !adf.corner_image.view || adf.adfs.empty())
        return Error{"cannot bind an ADF that is not uploaded", ErrorKind::invalid_argument};
    if (!targets.colour.view) return Error{"the colour target needs an image view", ErrorKind::invalid_argument};
    if (targets.width == 0 || targets.height == 0 || targets.width > kMaxImageSide || targets.height > kMaxImageSide)
        return Error{"trace targets must be 1.." + std::to_string(kMaxImageSide) + " pixels on each side",
                     ErrorKind::invalid_argument};
    struct Fixed {
        const TraceTarget& target;
        VkFormat format;
        const char* name;
    };
    for (const Fixed& f :
         {Fixed{targets.depth, VK_FORMAT_R32_SFLOAT, "depth"},
          Fixed{targets.normal, VK_FORMAT_R32G32B32A32_SFLOAT, "normal"},
          Fixed{targets.stats, VK_FORMAT_R32_UINT, "stats"}, Fixed{targets.hw_depth, VK_FORMAT_R32_SFLOAT, "hw_depth"},
          Fixed{targets.instance, VK_FORMAT_R32_UINT, "instance"}})
        if (f.target.view && f.target.format != f.format)
            return Error{std::string("the ") + f.name + " target must be " + format_text(f.format) + ", not " +
                             format_text(f.target.format) + " (TraceTarget::format)",
                         ErrorKind::unsupported};
    const std::uint32_t max_texels = context.properties().limits.maxTexelBufferElements;
    if (Result<void> s = check_max_instances(context, max_instances, "a trace binding"); !s) return s.error();
    if (std::uint32_t(recording) > std::uint32_t(Recording::replayable))
        return Error{"unknown Recording", ErrorKind::invalid_argument};
    const bool replayable = recording == Recording::replayable;
    const TraceKind kind = trace_kind(adf, targets.colour.format, false, replayable);
    if (Result<void> s = prepare(kind); !s) return s.error();
    // The tile list's buffer (layout.h, "The tile list"): one uint per tile.
    const std::uint64_t tile_count = std::uint64_t((targets.width + L::TRACE_WORKGROUP_X - 1) / L::TRACE_WORKGROUP_X) *
                                     ((targets.height + L::TRACE_WORKGROUP_Y - 1) / L::TRACE_WORKGROUP_Y);
    if (tile_count > max_texels)
        return Error{"trace targets of " + std::to_string(targets.width) + "x" + std::to_string(targets.height) +
                         " pixels need a list of " + std::to_string(tile_count) +
                         " tiles, more than this device's texel buffers hold (" + std::to_string(max_texels) +
                         "); use smaller targets",
                     ErrorKind::limit};
    if (replayable && tile_count > context.properties().limits.maxComputeWorkGroupCount[0])
        return Error{"replayable trace targets of " + std::to_string(targets.width) + "x" +
                         std::to_string(targets.height) + " pixels need " + std::to_string(tile_count) +
                         " workgroups in one indirect dispatch, more than this device allows (" +
                         std::to_string(context.properties().limits.maxComputeWorkGroupCount[0]) +
                         "); use smaller targets or Tracer::record",
                     ErrorKind::limit};
    if (impl_->live.size() >= impl_->max_bindings)
        return Error{"all " + std::to_string(impl_->max_bindings) +
                         " trace bindings of this tracer are in use: unbind the ones no longer needed, or create the "
                         "tracer with a larger TracerCreateInfo::max_bindings" +
                         (impl_->owns_pool ? "" : " (and a pool of trace_descriptor_pool_sizes() for it)"),
                     ErrorKind::limit};
    TraceBinding binding;
    binding.max_instances = max_instances;
    binding.recording = recording;
    Impl::Live live{};
    auto free_buffers = [&] {
        for (GpuBuffer* buffer : {&binding.tiles, &binding.instances, &binding.bvh, &binding.frame, &binding.indirect})
            destroy_buffer(context, *buffer);
        for (GpuImage& image : binding.placeholders) destroy_image(context, image);
    };
    // 1x1 stand-ins for the optional targets the host does not provide, in GENERAL layout. Each
    // binding has its own: the shader never writes them, but its image stores are there, and
    // synchronization validation sees two frames in flight writing one shared image.
    struct Absent {
        const TraceTarget& target;
        VkFormat format;
    };
    std::vector<VkImageView> stand_in;
    for (const Absent& a :
         {Absent{targets.depth, VK_FORMAT_R32_SFLOAT}, Absent{targets.normal, VK_FORMAT_R32G32B32A32_SFLOAT},
          Absent{targets.stats, VK_FORMAT_R32_UINT}, Absent{targets.hw_depth, VK_FORMAT_R32_SFLOAT},
          Absent{targets.instance, VK_FORMAT_R32_UINT}}) {
        if (a.target.view) {
            stand_in.push_back(a.target.view);
            continue;
        }
        auto image = create_image(context, VK_IMAGE_TYPE_2D, a.format, {1, 1, 1}, VK_IMAGE_USAGE_STORAGE_BIT,
                                  "trace placeholder image");
        if (!image) {
            free_buffers();
            return image.error();
        }
        binding.placeholders.push_back(*image);
        stand_in.push_back(image->view);
    }
    if (!binding.placeholders.empty())
        if (Result<void> s = submit_and_wait(context,
                                             [&](VkCommandBuffer cmd) {
                                                 for (const GpuImage& image : binding.placeholders)
                                                     image_barrier(cmd, image.image, kImageUndefined,
                                                                   kImageComputeStorageWrite);
                                             });
            !s) {
            free_buffers();
            return s.error();
        }
    // The frame's data: written by record() through the command buffer (device-local), or,
    // replayable, by write_frame() from the CPU (host-visible, mapped for the binding's life).
    struct Written {
        GpuBuffer* buffer;
        void** mapped;
        VkDeviceSize bytes;
        VkFormat format;  // UNDEFINED: no texel view
        VkBufferUsageFlags usage;
        const char* what;
    };
    const VkBufferUsageFlags texel = VK_BUFFER_USAGE_UNIFORM_TEXEL_BUFFER_BIT;
    for (const Written& w : {Written{&binding.tiles, &live.tiles_data, tile_count * sizeof(std::uint32_t),
                                     VK_FORMAT_R32_UINT, texel, "tile list buffer"},
                             Written{&binding.instances, &live.instances_data, instance_buffer_bytes(max_instances),
                                     kInstanceTexelFormat, texel, "instance buffer"},
                             Written{&binding.bvh, &live.bvh_data, bvh_buffer_bytes(max_instances),
                                     kInstanceTexelFormat, texel, "instance BVH buffer"},
                             Written{&binding.frame, &live.frame_data, sizeof(L::TraceFrame), VK_FORMAT_UNDEFINED,
                                     VK_BUFFER_USAGE_UNIFORM_BUFFER_BIT, "trace frame buffer"},
                             Written{&binding.indirect, &live.indirect_data, 2 * kIndirectStride, VK_FORMAT_UNDEFINED,
                                     VK_BUFFER_USAGE_INDIRECT_BUFFER_BIT, "trace indirect buffer"}}) {
        if (w.buffer == &binding.indirect && !replayable) continue;  // ordinary frames dispatch directly
        Result<GpuBuffer> buffer = GpuBuffer{};
        if (replayable) {
            // The GPU culling pass writes the tile list, the indirect commands and the frame
            // (which a host may copy out to see what it planned).
            const bool culled =
                w.buffer == &binding.tiles || w.buffer == &binding.indirect || w.buffer == &binding.frame;
            const VkBufferUsageFlags written = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | VK_BUFFER_USAGE_TRANSFER_SRC_BIT;
            auto host = create_host_buffer(context, w.bytes, w.usage | (culled ? written : 0u), w.what);
            if (host) *w.mapped = host->mapped;
            buffer = host ? Result<GpuBuffer>(host->buffer) : Result<GpuBuffer>(host.error());
        } else {
            buffer = create_buffer(context, w.bytes, w.usage | VK_BUFFER_USAGE_TRANSFER_DST_BIT,
                                   VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT, w.what);
        }
        if (!buffer) {
            free_buffers();
            return buffer.error();
        }
        *w.buffer = *buffer;
        if (w.format != VK_FORMAT_UNDEFINED)
            if (Result<void> s = create_texel_view(context, *w.buffer, w.format, w.what); !s) {
                free_buffers();
                return s.error();
            }
    }
    if (replayable) {  // a frame before the first write_frame() traces nothing
        std::memset(live.frame_data, 0, sizeof(L::TraceFrame));
        std::memset(live.indirect_data, 0, 2 * kIndirectStride);
    }
    VkDevice device = context.device();
    VkDescriptorSetAllocateInfo alloc{};
    alloc.sType = VK_STRUCTURE_TYPE_DESCRIPTOR_SET_ALLOCATE_INFO;
    alloc.descriptorPool = impl_->pool;
    alloc.descriptorSetCount = 1;
    alloc.pSetLayouts = &impl_->pipeline.set_layout;
    const VkResult allocated = vkAllocateDescriptorSets(device, &alloc, &binding.set);
    if (allocated != VK_SUCCESS) {
        free_buffers();
        Result<void> s = vk_check(allocated, "vkAllocateDescriptorSets (trace binding)");
        if (allocated == VK_ERROR_OUT_OF_POOL_MEMORY || allocated == VK_ERROR_FRAGMENTED_POOL)
            return Error{
                s.message() + ": the host's descriptor pool is full; size it with trace_descriptor_pool_sizes()",
                ErrorKind::limit, std::int32_t(allocated)};
        return s.error();
    }

    const std::pair<std::uint32_t, VkImageView> images[kTraceImages] = {
        {L::BINDING_COLOUR, targets.colour.view}, {L::BINDING_DEPTH, stand_in[0]},
        {L::BINDING_NORMAL, stand_in[1]},         {L::BINDING_STATS, stand_in[2]},
        {L::BINDING_HW_DEPTH, stand_in[3]},       {L::BINDING_INSTANCE_ID, stand_in[4]}};
    const std::pair<std::uint32_t, VkBufferView> buffers[kTraceTexelBuffers] = {
        {L::BINDING_NODES, adf.nodes.view},
        {L::BINDING_BUCKETS, adf.buckets.view},
        {L::BINDING_CORNERS, adf.corners.view},
        {L::BINDING_TILES, binding.tiles.view},
        {L::BINDING_INSTANCES, binding.instances.view},
        {L::BINDING_BVH, binding.bvh.view}};
    VkDescriptorImageInfo image_infos[kTraceImages];
    const VkDescriptorBufferInfo frame_info{binding.frame.buffer, 0, VK_WHOLE_SIZE};
    const VkDescriptorBufferInfo cull_infos[kTraceStorageBuffers] = {{binding.tiles.buffer, 0, VK_WHOLE_SIZE},
                                                                     {binding.indirect.buffer, 0, VK_WHOLE_SIZE},
                                                                     {binding.frame.buffer, 0, VK_WHOLE_SIZE}};
    const std::uint32_t cull_bindings[kTraceStorageBuffers] = {L::BINDING_CULL_TILES, L::BINDING_CULL_INDIRECT,
                                                               L::BINDING_CULL_FRAME};
    VkWriteDescriptorSet writes[kTraceImages + kTraceTexelBuffers + kTraceSampledImages + kTraceUniformBuffers +
                                kTraceStorageBuffers] = {};
    std::uint32_t n = 0;
    for (std::uint32_t i = 0; i < kTraceImages; ++i, ++n) {
        image_infos[i] = {VK_NULL_HANDLE, images[i].second, VK_IMAGE_LAYOUT_GENERAL};
        writes[n].descriptorType = kImage;
        writes[n].dstBinding = images[i].first;
        writes[n].pImageInfo = &image_infos[i];
    }
    for (std::uint32_t i = 0; i < kTraceTexelBuffers; ++i, ++n) {
        writes[n].descriptorType = kTexel;
        writes[n].dstBinding = buffers[i].first;
        writes[n].pTexelBufferView = &buffers[i].second;
    }
    const VkDescriptorImageInfo corner_image{VK_NULL_HANDLE, adf.corner_image.view,
                                             VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL};
    writes[n].descriptorType = kSampled;
    writes[n].dstBinding = L::BINDING_CORNER_IMAGE;
    writes[n++].pImageInfo = &corner_image;
    writes[n].descriptorType = kUniform;
    writes[n].dstBinding = L::BINDING_FRAME;
    writes[n++].pBufferInfo = &frame_info;
    // An ordinary binding leaves the culling's descriptors unwritten: no pipeline it runs reads them.
    for (std::uint32_t i = 0; replayable && i < kTraceStorageBuffers; ++i, ++n) {
        writes[n].descriptorType = kStorage;
        writes[n].dstBinding = cull_bindings[i];
        writes[n].pBufferInfo = &cull_infos[i];
    }
    for (VkWriteDescriptorSet& w : writes) {
        w.sType = VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET;
        w.dstSet = binding.set;
        w.descriptorCount = 1;
    }
    vkUpdateDescriptorSets(device, n, writes, 0, nullptr);
    binding.kind = kind;
    binding.upload_id = adf.upload_id;
    binding.width = targets.width;
    binding.height = targets.height;
    binding.has_depth = targets.depth.view != VK_NULL_HANDLE;
    binding.has_normal = targets.normal.view != VK_NULL_HANDLE;
    binding.has_stats = targets.stats.view != VK_NULL_HANDLE;
    binding.has_hw_depth = targets.hw_depth.view != VK_NULL_HANDLE;
    binding.has_instance = targets.instance.view != VK_NULL_HANDLE;
    live.set = binding.set;
    live.tiles = binding.tiles;
    live.instances = binding.instances;
    live.bvh = binding.bvh;
    live.frame = binding.frame;
    live.indirect = binding.indirect;
    live.placeholders = binding.placeholders;
    impl_->live.push_back(live);
    return binding;
}

void Tracer::unbind(TraceBinding& binding) {
    auto& live = impl_->live;
    const auto it = std::find_if(live.begin(), live.end(), [&](const Impl::Live& b) { return b.set == binding.set; });
    if (binding.set && it != live.end()) {
        vkFreeDescriptorSets(impl_->context->device(), impl_->pool, 1, &binding.set);
        for (GpuBuffer* buffer : {&it->tiles, &it->instances, &it->bvh, &it->frame, &it->indirect})
            destroy_buffer(*impl_->context, *buffer);
        for (GpuImage& image : it->placeholders) destroy_image(*impl_->context, image);
        live.erase(it);
    }
    binding.set = VK_NULL_HANDLE;
    binding.tiles = binding.instances = binding.bvh = binding.frame = binding.indirect = GpuBuffer{};
    binding.placeholders.clear();
}

TraceCamera trace_camera(const Camera& camera, std::uint32_t width, std::uint32_t height) {
    const RayFrame frame = ray_frame(camera, int(width), int(height));
    TraceCamera c;
    c.eye = frame.origin;
    c.forward = frame.forward;
    c.right = frame.right * (frame.tan_half_fov * frame.aspect);
    c.up = frame.up * frame.tan_half_fov;
    // The matching Vulkan matrices, for the hw_depth output: near and far bracket the scene
    // generously around the target.
    const float distance = glm::length(camera.target - camera.eye);
    glm::mat4 projection =
        glm::perspectiveRH_ZO(glm::radians(camera.fov_degrees), frame.aspect, 1e-3f * distance, 1e3f * distance);
    projection[1][1] *= -1.0f;
    c.view_projection = projection * glm::lookAtRH(camera.eye, camera.target, camera.up);
    return c;
}

Result<TraceCamera> trace_camera(const glm::mat4& view, const glm::mat4& projection) {
    const glm::dmat4 view_projection = glm::dmat4(projection) * glm::dmat4(view);
    const glm::dmat4 inverse = glm::inverse(view_projection);
    const glm::dvec3 eye = glm::dvec3(glm::inverse(glm::dmat4(view))[3]);
    // Points on the far plane (NDC z = 1), Vulkan's NDC y pointing down: the direction to them
    // is affine in the pixel coordinates for every perspective projection.
    auto direction = [&](double x, double y) {
        const glm::dvec4 p = inverse * glm::dvec4(x, -y, 1.0, 1.0);
        return glm::dvec3(p) / p.w - eye;
    };
    const glm::dvec3 centre = direction(0, 0);
    TraceCamera c;
    c.eye = glm::vec3(eye);
    c.forward = glm::vec3(centre);
    c.right = glm::vec3(direction(1, 0) - centre);
    c.up = glm::vec3(direction(0, 1) - centre);
    c.view_projection = glm::mat4(view_projection);
    for (const glm::vec3& v : {c.eye, c.forward, c.right, c.up})
        if (!std::isfinite(v.x) || !std::isfinite(v.y) || !std::isfinite(v.z))
            return Error{"the view and projection matrices do not describe a perspective camera (not invertible?)"};
    if (glm::length(glm::cross(c.right, c.up)) < 1e-12f * glm::dot(c.forward, c.forward))
        return Error{"the projection matrix maps the image to a line or a point"};
    return c;
}

Result<void> Tracer::record(VkCommandBuffer cmd, const TraceBinding& binding, const GpuAdf& adf, const Camera& camera,
                            const TraceOptions& options) const {
    if (Result<void> s = validate(camera); !s) return s;
    return record(cmd, binding, adf, trace_camera(camera, binding.width, binding.height), options);
}

Result<void> Tracer::record(VkCommandBuffer cmd, const TraceBinding& binding, const GpuAdf& adf,
                            const TraceCamera& camera, const TraceOptions& options, const glm::mat4& model) const {
    const TraceInstance instance{0, glm::dmat4(model), 0, glm::vec3(1.0f)};
    return record(cmd, binding, adf, camera, options, std::span<const TraceInstance>(&instance, 1));
}

namespace {

// What one frame needs, worked out on the CPU: its push constants (or frame buffer), instance
// records, BVH and, unless the GPU culls, the tile list. Checks everything first.
struct PlannedFrame {
    L::TraceParams params{};
    FrameInstances instances;
    TileList tiles;
};

Result<PlannedFrame> plan_frame(const TraceBinding& binding, const GpuAdf& adf, const TraceCamera& camera,
                                const TraceOptions& options, std::span<const TraceInstance> instances,
                                bool plan_tile_list = true) {
    if (!binding.set) return Error{"the trace binding is empty", ErrorKind::invalid_argument};
    if (binding.kind.mode != adf.mode || binding.kind.corners != adf.corner_path || binding.upload_id != adf.upload_id)
        return Error{"the trace binding was made for another ADF (bind again after every upload)",
                     ErrorKind::invalid_argument};
    if (Result<void> s = validate(options); !s) return s.error();
    if ((options.depth && !binding.has_depth) || (options.normal && !binding.has_normal) ||
        (options.stats && !binding.has_stats) || (options.hw_depth && !binding.has_hw_depth) ||
        (options.instance && !binding.has_instance))
        return Error{"an output is switched on in TraceOptions but its target was not given to Tracer::bind",
                     ErrorKind::invalid_argument};
    if (instances.size() > binding.max_instances)
        return Error{std::to_string(instances.size()) + " instances, but the trace binding was made for at most " +
                         std::to_string(binding.max_instances) + " (Tracer::bind's max_instances)",
                     ErrorKind::limit};
    for (const glm::vec3& v : {camera.eye, camera.forward, camera.right, camera.up})
        if (!std::isfinite(v.x) || !std::isfinite(v.y) || !std::isfinite(v.z))
            return Error{"the camera is not finite", ErrorKind::invalid_argument};
    auto frame = plan_instances(adf, camera, instances);
    if (!frame) return frame.error();

    PlannedFrame planned;
    L::TraceParams& params = planned.params;
    const std::uint32_t traced_instances = std::uint32_t(frame->bvh.size() / L::BVH_NODE_TEXELS + 1) / 2;
    float count_bits;
    std::memcpy(&count_bits, &traced_instances, sizeof count_bits);
    params.eye = glm::vec4(camera.eye, options.hit_epsilon);
    params.forward = glm::vec4(camera.forward, options.step_scale);
    params.right = glm::vec4(camera.right, count_bits);
    params.up = glm::vec4(camera.up, 0.0f);
    const std::uint32_t outputs =
        (options.depth ? L::OUTPUT_DEPTH : 0u) | (options.normal ? L::OUTPUT_NORMAL : 0u) |
        (options.stats ? L::OUTPUT_STATS : 0u) | (options.hw_depth ? L::OUTPUT_HW_DEPTH : 0u) |
        (options.instance ? L::OUTPUT_INSTANCE : 0u) | (options.soft_shadows ? L::SHADE_SOFT_SHADOWS : 0u) |
        (options.ambient_occlusion ? L::SHADE_AMBIENT_OCCLUSION : 0u) |
        (options.cross_clear_leaves ? L::TRACE_CROSS_CLEAR : 0u) |
        (options.colour_encoding == ColourEncoding::linear ? L::OUTPUT_LINEAR_COLOUR : 0u) |
        (options.transparent_misses ? L::OUTPUT_TRANSPARENT_MISSES : 0u);
    params.size =
        glm::uvec4(binding.width, binding.height, options.max_steps | (std::uint32_t(options.view) << 16), outputs);

    // Which tiles are traced: with culling, those whose rays can reach a part of an instance that
    // can hold the surface; the others get misses from the variant without the tracer's code
    // (see layout.h on why a tile of misses costs the whole tracer otherwise).
    if (plan_tile_list)
        planned.tiles = plan_tiles(binding.width, binding.height, camera, adf, instances, *frame, options.cull_tiles);
    planned.instances = std::move(*frame);
    return planned;
}

// The traced tiles' and the missed tiles' pipelines of a binding's kind for these options.
// Compiled by create(), prepare() or bind(), never here: a kind that is not ready is an error.
Result<std::pair<VkPipeline, VkPipeline>> frame_pipelines(const Tracer::Impl& impl, const TraceBinding& binding,
                                                          const TraceOptions& options) {
    TraceKind kind = binding.kind;
    kind.effects = needs_effects(options);
    auto module = colour_module(*impl.context, kind.colour_format);
    const VkPipeline traced = module ? impl.pipeline.pipeline(*module, kind_variant(kind, false)) : VK_NULL_HANDLE;
    const VkPipeline misses = module ? impl.pipeline.pipeline(*module, kind_variant(kind, true)) : VK_NULL_HANDLE;
    if (!traced || !misses)
        return Error{kind.effects ? std::string("soft shadows and ambient occlusion need their pipelines: call "
                                                "Tracer::prepare(trace_kind(adf, colour_format, true") +
                                        (kind.replayable ? ", true" : "") + ")) first"
                                  : "the trace binding was made by another tracer (bind the ADF with this one)",
                     ErrorKind::invalid_argument};
    return std::pair{traced, misses};
}

}  // namespace

Result<void> Tracer::record(VkCommandBuffer cmd, const TraceBinding& binding, const GpuAdf& adf,
                            const TraceCamera& camera, const TraceOptions& options,
                            std::span<const TraceInstance> instances) const {
    if (binding.recording == Recording::replayable)
        return Error{"a replayable trace binding is recorded with record_replayable() and fed by write_frame()",
                     ErrorKind::invalid_argument};
    auto planned = plan_frame(binding, adf, camera, options, instances);
    if (!planned) return planned.error();
    L::TraceParams params = planned->params;
    const TileList& tiles = planned->tiles;
    const FrameInstances* frame = &planned->instances;
    auto pipelines = frame_pipelines(*impl_, binding, options);
    if (!pipelines) return pipelines.error();
    const auto [traced, misses] = *pipelines;

    auto stamp = [&](std::uint32_t i) {
        if (options.timestamp_pool)
            vkCmdWriteTimestamp(cmd, VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, options.timestamp_pool,
                                options.first_timestamp + i);
    };
    stamp(0);
    // The frame's data goes into the binding's buffers through the command buffer, ordered with
    // the frames on the queue.
    const BufferUpdate updates[] = {
        {binding.tiles.buffer, tiles.codes.data(), tiles.codes.size() * sizeof(std::uint32_t)},
        {binding.instances.buffer, frame->records.data(), frame->records.size() * sizeof(glm::uvec4)},
        {binding.bvh.buffer, frame->bvh.data(), frame->bvh.size() * sizeof(glm::uvec4)}};
    record_buffer_updates(cmd, updates);
    stamp(1);

    vkCmdBindDescriptorSets(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, impl_->pipeline.layout, 0, 1, &binding.set, 0,
                            nullptr);
    // Two runs of the list, each in dispatches of at most the device's workgroup count; the
    // traced tiles also in dispatches of a bounded number of ray steps (max_dispatch_ray_steps).
    const std::uint32_t device_groups = impl_->context->properties().limits.maxComputeWorkGroupCount[0];
    const std::uint64_t rays_per_group = L::TRACE_WORKGROUP_X * L::TRACE_WORKGROUP_Y;
    const std::uint64_t step_groups = std::max<std::uint64_t>(
        1, impl_->context->internals().max_dispatch_ray_steps / (rays_per_group * options.max_steps));
    const std::uint32_t traced_groups = std::uint32_t(std::min<std::uint64_t>(device_groups, step_groups));
    bool first_dispatch = true;
    std::uint32_t part = 2;
    for (auto [begin, end, pipeline, max_groups] :
         {std::tuple{0u, tiles.traced, traced, traced_groups},
          std::tuple{tiles.traced, std::uint32_t(tiles.codes.size()), misses, device_groups}}) {
        if (begin == end) {
            stamp(part++);
            continue;
        }
        vkCmdBindPipeline(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, pipeline);
        for (std::uint32_t first = begin; first < end; first += max_groups) {
            if (!first_dispatch) {
                // The dispatches write disjoint pixels of the same images; the barrier keeps
                // that well-defined for the synchronisation rules, which see whole images.
                VkMemoryBarrier barrier{VK_STRUCTURE_TYPE_MEMORY_BARRIER, nullptr, VK_ACCESS_SHADER_WRITE_BIT,
                                        VK_ACCESS_SHADER_WRITE_BIT};
                vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, 0,
                                     1, &barrier, 0, nullptr, 0, nullptr);
            }
            first_dispatch = false;
            std::memcpy(&params.up.w, &first, sizeof(first));
            vkCmdPushConstants(cmd, impl_->pipeline.layout, VK_SHADER_STAGE_COMPUTE_BIT, 0, sizeof(params), &params);
            vkCmdDispatch(cmd, std::min(max_groups, end - first), 1, 1);
        }
        stamp(part++);
    }
    return success();
}

Result<void> Tracer::record_replayable(VkCommandBuffer cmd, const TraceBinding& binding, const GpuAdf& adf,
                                       const TraceOptions& options) const {
    if (binding.recording != Recording::replayable)
        return Error{"record_replayable() needs a binding made with Recording::replayable",
                     ErrorKind::invalid_argument};
    if (binding.kind.mode != adf.mode || binding.upload_id != adf.upload_id)
        return Error{"the trace binding was made for another ADF (bind again after every upload)",
                     ErrorKind::invalid_argument};
    if (Result<void> s = validate(options); !s) return s;
    auto live =
        std::find_if(impl_->live.begin(), impl_->live.end(), [&](const Impl::Live& b) { return b.set == binding.set; });
    if (live == impl_->live.end())
        return Error{"the trace binding was made by another tracer (bind the ADF with this one)",
                     ErrorKind::invalid_argument};
    auto pipelines = frame_pipelines(*impl_, binding, options);
    if (!pipelines) return pipelines.error();
    live->recorded_effects = needs_effects(options) ? 1 : 0;
    live->recorded_gpu_cull = options.cull_tiles_on_gpu ? 1 : 0;

    auto stamp = [&](std::uint32_t i) {
        if (options.timestamp_pool)
            vkCmdWriteTimestamp(cmd, VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, options.timestamp_pool,
                                options.first_timestamp + i);
    };
    stamp(0);
    vkCmdBindDescriptorSets(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, impl_->pipeline.layout, 0, 1, &binding.set, 0,
                            nullptr);
    if (options.cull_tiles_on_gpu) {
        // The culling pass rewrites what the previous replay's dispatches read (tile list,
        // indirect commands, frame buffer): after them; the trace dispatches read what it wrote.
        vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT | VK_PIPELINE_STAGE_DRAW_INDIRECT_BIT,
                             VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, 0, 0, nullptr, 0, nullptr, 0, nullptr);
        vkCmdBindPipeline(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, impl_->cull.pipeline(0, 0));
        vkCmdDispatch(cmd, 1, 1, 1);
        VkMemoryBarrier culled{
            VK_STRUCTURE_TYPE_MEMORY_BARRIER, nullptr, VK_ACCESS_SHADER_WRITE_BIT,
            VK_ACCESS_INDIRECT_COMMAND_READ_BIT | VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_UNIFORM_READ_BIT};
        vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT,
                             VK_PIPELINE_STAGE_DRAW_INDIRECT_BIT | VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, 0, 1, &culled,
                             0, nullptr, 0, nullptr);
    }
    stamp(1);  // no buffer update: write_frame() (and the culling pass) wrote the frame's data
    // The shader reads its parameters from the frame buffer; the push constants it also
    // declares are set once, so that every value it can read is defined.
    const L::TraceParams unused{};
    vkCmdPushConstants(cmd, impl_->pipeline.layout, VK_SHADER_STAGE_COMPUTE_BIT, 0, sizeof(unused), &unused);
    vkCmdBindPipeline(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, pipelines->first);
    vkCmdDispatchIndirect(cmd, binding.indirect.buffer, 0);
    stamp(2);
    // The dispatches write disjoint pixels of the same images (as in record()).
    VkMemoryBarrier barrier{VK_STRUCTURE_TYPE_MEMORY_BARRIER, nullptr, VK_ACCESS_SHADER_WRITE_BIT,
                            VK_ACCESS_SHADER_WRITE_BIT};
    vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, 0, 1,
                         &barrier, 0, nullptr, 0, nullptr);
    vkCmdBindPipeline(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, pipelines->second);
    vkCmdDispatchIndirect(cmd, binding.indirect.buffer, kIndirectStride);
    stamp(3);
    return success();
}

Result<void> Tracer::write_frame(const TraceBinding& binding, const GpuAdf& adf, const TraceCamera& camera,
                                 const TraceOptions& options, std::span<const TraceInstance> instances) const {
    if (binding.recording != Recording::replayable)
        return Error{"write_frame() needs a binding made with Recording::replayable", ErrorKind::invalid_argument};
    auto live =
        std::find_if(impl_->live.begin(), impl_->live.end(), [&](const Impl::Live& b) { return b.set == binding.set; });
    if (live == impl_->live.end())
        return Error{"the trace binding was made by another tracer (bind the ADF with this one)",
                     ErrorKind::invalid_argument};
    if (live->recorded_effects >= 0 && (live->recorded_effects == 1) != needs_effects(options))
        return Error{std::string("the replayed command buffer was recorded ") +
                         (live->recorded_effects ? "with" : "without") +
                         " soft shadows and occlusion compiled in; record it again for these options",
                     ErrorKind::invalid_argument};
    if (live->recorded_gpu_cull >= 0 && (live->recorded_gpu_cull == 1) != options.cull_tiles_on_gpu)
        return Error{std::string("the replayed command buffer was recorded ") +
                         (live->recorded_gpu_cull ? "with" : "without") +
                         " the GPU tile culling pass; give write_frame() the same TraceOptions::cull_tiles_on_gpu",
                     ErrorKind::invalid_argument};
    const bool gpu_culls = options.cull_tiles_on_gpu;
    auto planned = plan_frame(binding, adf, camera, options, instances, !gpu_culls);
    if (!planned) return planned.error();
    const FrameInstances& frame = planned->instances;
    std::memcpy(live->instances_data, frame.records.data(), frame.records.size() * sizeof(glm::uvec4));
    std::memcpy(live->bvh_data, frame.bvh.data(), frame.bvh.size() * sizeof(glm::uvec4));
    L::TraceFrame parameters{};
    parameters.params = planned->params;  // up.w 0: the traced tiles start the list
    const std::uint32_t tile_count = ((binding.width + L::TRACE_WORKGROUP_X - 1) / L::TRACE_WORKGROUP_X) *
                                     ((binding.height + L::TRACE_WORKGROUP_Y - 1) / L::TRACE_WORKGROUP_Y);
    if (gpu_culls) {  // the culling pass writes the tile list, tiles.x and the indirect commands
        parameters.tiles = glm::uvec4(0u, tile_count, options.cull_tiles ? L::TRACE_FRAME_CULL : 0u, 0u);
        std::memcpy(live->frame_data, &parameters, sizeof parameters);
        return success();
    }
    const TileList& tiles = planned->tiles;
    std::memcpy(live->tiles_data, tiles.codes.data(), tiles.codes.size() * sizeof(std::uint32_t));
    parameters.tiles = glm::uvec4(tiles.traced, std::uint32_t(tiles.codes.size()), 0u, 0u);
    std::memcpy(live->frame_data, &parameters, sizeof parameters);
    const VkDispatchIndirectCommand dispatches[2] = {{tiles.traced, 1, 1},
                                                     {std::uint32_t(tiles.codes.size()) - tiles.traced, 1, 1}};
    auto* indirect = static_cast<std::uint8_t*>(live->indirect_data);
    std::memcpy(indirect, &dispatches[0], sizeof dispatches[0]);
    std::memcpy(indirect + kIndirectStride, &dispatches[1], sizeof dispatches[1]);
    return success();
}

}  // namespace vkadf
