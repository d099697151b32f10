// The host-geometry pass: soft shadows and ambient occlusion that ADF instances cast on the
// host's own raster geometry, the way engines light their G-buffer with distance fields. From
// the host's depth buffer (and, if it has them, its normals) and its camera, record() writes two
// factors per pixel, 1 = lit / open, for the host to multiply into its own lighting: r = soft
// shadow of the light, g = ambient occlusion. The host's own geometry casts nothing.
//
// Synchronisation contract of HostLighting::record (checked by the validation layer in the tests):
//  - before: the depth (and normal) images are in the layouts given to bind() and the host's
//    writes to them are available to VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT /
//    VK_ACCESS_SHADER_READ_BIT; the output image is in VK_IMAGE_LAYOUT_GENERAL, earlier accesses
//    available to COMPUTE_SHADER / SHADER_WRITE; the GpuAdf is as its upload left it. The command
//    buffer is from the context's queue family, outside a render pass.
//  - during: record() writes the instance records and their BVH into the binding's own buffers
//    (vkCmdUpdateBuffer between an execution barrier COMPUTE_SHADER -> TRANSFER and a
//    TRANSFER_WRITE -> SHADER_READ barrier on them), then dispatches one invocation per pixel:
//    it samples depth and normals and writes the output (storage-image writes only). It changes
//    no layout.
//  - after: the host inserts a barrier from COMPUTE_SHADER / SHADER_WRITE to whatever reads the
//    output next.
// record() compiles nothing and allocates nothing on the device.
#pragma once

#include <cstdint>
#include <memory>
#include <span>

#include <glm/glm.hpp>
#include <vulkan/vulkan.h>

#include "vkadf/gpu.h"
#include "vkadf/tracer.h"

namespace vkadf {

// The host's images, all width x height:
//  - depth (required): a sampled view of the host's depth, only the depth aspect (D32_SFLOAT,
//    D16_UNORM, X8_D24_UNORM_PACK32, D24_UNORM_S8_UINT, D32_SFLOAT_S8_UINT, or R32_SFLOAT holding
//    clip z / clip w), in depth_layout; 1 (the far plane, Vulkan's 0..1 depth) is "no geometry".
//  - normal (optional): a sampled view of unit world-space normals in xyz (any float or SNORM
//    colour format), in normal_layout. Without it the normals are derived from the depth (on
//    each axis from the neighbour nearer in depth).
//  - output (required): an R8G8B8A8_UNORM storage view in VK_IMAGE_LAYOUT_GENERAL: r shadow,
//    g occlusion, b 0, a 1; pixels without geometry get (1, 1, 0, 1).
struct HostLightingTargets {
    std::uint32_t width = 0;
    std::uint32_t height = 0;
    VkImageView depth = VK_NULL_HANDLE;
    VkImageLayout depth_layout = VK_IMAGE_LAYOUT_DEPTH_STENCIL_READ_ONLY_OPTIMAL;
    VkImageView normal = VK_NULL_HANDLE;
    VkImageLayout normal_layout = VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL;
    TraceTarget output;
};

// The tracer's own penumbra sharpness (shaders/layout.h: SOFT_SHADOW_SHARPNESS).
inline constexpr float kSoftShadowSharpness = 16.0f;

struct HostLightingOptions {
    bool soft_shadows = true;
    bool ambient_occlusion = true;
    // Unit-free direction towards the light, world space (normalized by record()).
    glm::vec3 light_direction{0.4f, 1.0f, 0.6f};
    // Penumbra sharpness k (Quilez's min of k distance / way): the tracer's own is
    // kSoftShadowSharpness; larger is harder (the hard-shadow limit as k grows).
    float shadow_sharpness = kSoftShadowSharpness;
    // World units out from the surface at which occlusion is read; 0: 5% of the largest
    // instance's root cube, the tracer's own radius on a single ADF.
    float occlusion_radius = 0.0f;
    // World units the shadow ray starts off the surface, so that depth quantization does not
    // make it start inside an instance it touches; 0: 1% of the occlusion radius.
    float shadow_offset = 0.0f;
};
Result<void> validate(const HostLightingOptions& options);

// A descriptor set tying one GpuAdf to one set of host images, and the buffers record() writes
// the frame's instances into; one per frame in flight, given back with HostLighting::unbind.
struct HostLightingBinding {
    VkDescriptorSet set = VK_NULL_HANDLE;
    GpuBuffer instances;   // the instance records and
    GpuBuffer bvh;         // the BVH of their bounds (shaders/layout.h, "Scenes")
    GpuImage placeholder;  // a 1x1 stand-in for the normal image when none is given
    std::uint32_t width = 0, height = 0, max_instances = 1;
    bool has_normal = false;
    Mode mode = Mode::pseudo_tricubic;
    std::uint64_t upload_id = 0;  // the GpuAdf it was made for
};

// Descriptors that `bindings` host-lighting bindings take, for sizing a pool.
std::vector<VkDescriptorPoolSize> host_lighting_descriptor_pool_sizes(std::uint32_t bindings);

class HostLighting {
public:
    // max_bindings: the most bindings alive at once (its own descriptor pool's size).
    static Result<std::unique_ptr<HostLighting>> create(Context& context, std::uint32_t max_bindings = 8);
    ~HostLighting();
    HostLighting(const HostLighting&) = delete;
    HostLighting& operator=(const HostLighting&) = delete;

    // Compiles the pipeline of the ADF's kind (mode, gradient format, corner path) if not yet made.
    Result<HostLightingBinding> bind(const GpuAdf& adf, const HostLightingTargets& targets,
                                     std::uint32_t max_instances = 1);
    void unbind(HostLightingBinding& binding);

    // Records the pass (see the contract above) for the host's camera: the view and projection
    // it rasterized with (Vulkan conventions, as trace_camera(view, projection) takes them) and
    // the instances of the frame, placed as Tracer::record takes them.
    Result<void> record(VkCommandBuffer cmd, const HostLightingBinding& binding, const GpuAdf& adf,
                        const glm::mat4& view, const glm::mat4& projection, const HostLightingOptions& options,
                        std::span<const TraceInstance> instances) const;

    struct Impl;

private:
    explicit HostLighting(std::unique_ptr<Impl> impl);
    std::unique_ptr<Impl> impl_;
};

}  // namespace vkadf
