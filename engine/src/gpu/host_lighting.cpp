#include "vkadf/host_lighting.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <vector>

#include "gpu/context_internal.h"
#include "gpu/frame_plan.h"
#include "gpu/instance_buffers.h"
#include "gpu/pipeline.h"
#include "gpu/resources.h"
#include "host_light_comp.h"
#include "shaders/layout.h"

namespace vkadf {

namespace L = layout;

namespace {

// The descriptor set, by binding number (shaders/layout.h): the ADF's buffers, the host's
// images, then the frame's instance records and BVH at the tracer's numbers.
constexpr VkDescriptorType kTexel = VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER,
                           kSampled = VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER,
                           kStorage = VK_DESCRIPTOR_TYPE_STORAGE_IMAGE, kCornerImage = VK_DESCRIPTOR_TYPE_SAMPLED_IMAGE;
constexpr VkDescriptorType kBindings[] = {kTexel,   kTexel,         kTexel,         kSampled,       kSampled,
                                          kStorage, kUnusedBinding, kUnusedBinding, kUnusedBinding, kTexel,
                                          kTexel,   kUnusedBinding, kCornerImage};
static_assert(kSoftShadowSharpness == L::SOFT_SHADOW_SHARPNESS);
static_assert(L::BINDING_HOST_DEPTH == 3 && L::BINDING_HOST_NORMAL == 4 && L::BINDING_HOST_LIGHT == 5 &&
              L::BINDING_INSTANCES == 9 && L::BINDING_BVH == 10 && L::BINDING_CORNER_IMAGE == 12);

bool finite(const glm::vec3& v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }

}  // namespace

std::vector<VkDescriptorPoolSize> host_lighting_descriptor_pool_sizes(std::uint32_t bindings) {
    return {{kTexel, 5 * bindings}, {kSampled, 2 * bindings}, {kStorage, bindings}, {kCornerImage, bindings}};
}

Result<void> validate(const HostLightingOptions& o) {
    if (!finite(o.light_direction) || glm::length(o.light_direction) < 1e-12f)
        return Error{"the light direction must be a finite, non-zero vector", ErrorKind::invalid_argument};
    if (!std::isfinite(o.shadow_sharpness) || !(o.shadow_sharpness >= 1.0f) || o.shadow_sharpness > 1e6f)
        return Error{"the shadow sharpness must be in 1..1e6 (the tracer's is 16)", ErrorKind::invalid_argument};
    if (!std::isfinite(o.occlusion_radius) || o.occlusion_radius < 0.0f)
        return Error{"the occlusion radius must be 0 (automatic) or a positive distance", ErrorKind::invalid_argument};
    if (!std::isfinite(o.shadow_offset) || o.shadow_offset < 0.0f)
        return Error{"the shadow offset must be 0 (automatic) or a positive distance", ErrorKind::invalid_argument};
    return success();
}

struct HostLighting::Impl {
    Context* context = nullptr;
    ComputePipeline pipeline;
    VkDescriptorPool pool = VK_NULL_HANDLE;
    VkSampler sampler = VK_NULL_HANDLE;
    std::uint32_t max_bindings = 0;
    std::vector<HostLightingBinding> live;  // freed with the pass if the host forgets them
    void free(HostLightingBinding& b) {
        if (b.set) vkFreeDescriptorSets(context->device(), pool, 1, &b.set);
        destroy_buffer(*context, b.instances);
        destroy_buffer(*context, b.bvh);
        destroy_image(*context, b.placeholder);
        b.set = VK_NULL_HANDLE;
    }
    ~Impl() {
        if (!context) return;
        for (HostLightingBinding& b : live) free(b);
        VkDevice device = context->device();
        if (pool) vkDestroyDescriptorPool(device, pool, context->allocator());
        if (sampler) vkDestroySampler(device, sampler, context->allocator());
        destroy_compute_pipeline(*context, pipeline);
    }
};

HostLighting::HostLighting(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
HostLighting::~HostLighting() = default;

Result<std::unique_ptr<HostLighting>> HostLighting::create(Context& context, std::uint32_t max_bindings) {
    if (max_bindings < 1 || max_bindings > 65536)
        return Error{"HostLighting: max_bindings must be in 1..65536", ErrorKind::invalid_argument};
    auto impl = std::make_unique<Impl>();
    impl->context = &context;
    impl->max_bindings = max_bindings;
    auto pipeline = create_compute_pipeline(context, {{host_light_comp_spirv, sizeof(host_light_comp_spirv)}},
                                            std::vector<VkDescriptorType>(std::begin(kBindings), std::end(kBindings)),
                                            sizeof(L::HostLightParams));
    if (!pipeline) return Error{"cannot create the host-lighting pass: " + pipeline.message(), pipeline.error().kind};
    impl->pipeline = *pipeline;

    VkSamplerCreateInfo sampler{};
    sampler.sType = VK_STRUCTURE_TYPE_SAMPLER_CREATE_INFO;
    sampler.magFilter = sampler.minFilter = VK_FILTER_NEAREST;
    sampler.mipmapMode = VK_SAMPLER_MIPMAP_MODE_NEAREST;
    sampler.addressModeU = sampler.addressModeV = sampler.addressModeW = VK_SAMPLER_ADDRESS_MODE_CLAMP_TO_EDGE;
    if (Result<void> s = vk_check(vkCreateSampler(context.device(), &sampler, context.allocator(), &impl->sampler),
                                  "vkCreateSampler (host lighting)");
        !s)
        return s.error();

    const std::vector<VkDescriptorPoolSize> sizes = host_lighting_descriptor_pool_sizes(max_bindings);
    VkDescriptorPoolCreateInfo pool{};
    pool.sType = VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO;
    pool.flags = VK_DESCRIPTOR_POOL_CREATE_FREE_DESCRIPTOR_SET_BIT;
    pool.maxSets = max_bindings;
    pool.poolSizeCount = std::uint32_t(sizes.size());
    pool.pPoolSizes = sizes.data();
    if (Result<void> s = vk_check(vkCreateDescriptorPool(context.device(), &pool, context.allocator(), &impl->pool),
                                  "vkCreateDescriptorPool (host lighting)");
        !s)
        return s.error();
    return std::unique_ptr<HostLighting>(new HostLighting(std::move(impl)));
}

Result<HostLightingBinding> HostLighting::bind(const GpuAdf& adf, const HostLightingTargets& targets,
                                               std::uint32_t max_instances) {
    Context& context = *impl_->context;
    if (!adf.nodes.view || !adf.buckets.view || !adf.corners.view || adf.adfs.empty())
        return Error{"cannot bind an ADF that is not uploaded", ErrorKind::invalid_argument};
    if (!targets.depth) return Error{"the host lighting needs the host's depth image", ErrorKind::invalid_argument};
    if (!targets.output.view) return Error{"the host lighting needs an output image", ErrorKind::invalid_argument};
    if (targets.output.format != VK_FORMAT_R8G8B8A8_UNORM)
        return Error{"the host lighting's output must be R8G8B8A8_UNORM (HostLightingTargets::output.format)",
                     ErrorKind::unsupported};
    if (targets.width == 0 || targets.height == 0 || targets.width > kMaxImageSide || targets.height > kMaxImageSide)
        return Error{"host lighting images must be 1.." + std::to_string(kMaxImageSide) + " pixels on each side",
                     ErrorKind::invalid_argument};
    if (Result<void> s = check_max_instances(context, max_instances, "a host-lighting binding"); !s) return s.error();
    if (impl_->live.size() >= impl_->max_bindings)
        return Error{"all " + std::to_string(impl_->max_bindings) +
                         " host-lighting bindings are in use: unbind one, or create the pass with more",
                     ErrorKind::limit};

    // The pipeline of the ADF's kind (mode, gradients, corner path), here, so that record() never
    // compiles.
    if (Result<void> s = ensure_variant(context, impl_->pipeline, 0, pipeline_variant(adf)); !s)
        return Error{"cannot create the host-lighting pipeline: " + s.message(), s.error().kind};

    HostLightingBinding b;
    b.width = targets.width;
    b.height = targets.height;
    b.max_instances = max_instances;
    b.has_normal = targets.normal != VK_NULL_HANDLE;
    b.mode = adf.mode;
    b.upload_id = adf.upload_id;
    auto fail = [&](const Error& e) -> Result<HostLightingBinding> {
        impl_->free(b);
        return e;
    };
    if (Result<void> s = create_instance_buffers(context, max_instances, b.instances, b.bvh, "host-lighting"); !s)
        return fail(s.error());
    VkImageView normal = targets.normal;
    VkImageLayout normal_layout = targets.normal_layout;
    if (!normal) {
        auto image = create_image(context, VK_IMAGE_TYPE_2D, VK_FORMAT_R8G8B8A8_UNORM, {1, 1, 1},
                                  VK_IMAGE_USAGE_SAMPLED_BIT, "host-lighting placeholder image");
        if (!image) return fail(image.error());
        b.placeholder = *image;
        if (Result<void> s = submit_and_wait(
                context,
                [&](VkCommandBuffer cmd) { image_barrier(cmd, image->image, kImageUndefined, kImageComputeSampled); });
            !s)
            return fail(s.error());
        normal = b.placeholder.view;
        normal_layout = VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL;
    }

    VkDescriptorSetAllocateInfo alloc{};
    alloc.sType = VK_STRUCTURE_TYPE_DESCRIPTOR_SET_ALLOCATE_INFO;
    alloc.descriptorPool = impl_->pool;
    alloc.descriptorSetCount = 1;
    alloc.pSetLayouts = &impl_->pipeline.set_layout;
    if (Result<void> s = vk_check(vkAllocateDescriptorSets(context.device(), &alloc, &b.set),
                                  "vkAllocateDescriptorSets (host lighting)");
        !s)
        return fail(s.error());

    const VkDescriptorImageInfo images[4] = {
        {impl_->sampler, targets.depth, targets.depth_layout},
        {impl_->sampler, normal, normal_layout},
        {VK_NULL_HANDLE, targets.output.view, VK_IMAGE_LAYOUT_GENERAL},
        {VK_NULL_HANDLE, adf.corner_image.view, VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL}};
    const VkBufferView buffers[5] = {adf.nodes.view, adf.buckets.view, adf.corners.view, b.instances.view, b.bvh.view};
    const std::uint32_t buffer_bindings[5] = {L::BINDING_NODES, L::BINDING_BUCKETS, L::BINDING_CORNERS,
                                              L::BINDING_INSTANCES, L::BINDING_BVH};
    std::vector<VkWriteDescriptorSet> writes;
    auto write = [&](std::uint32_t binding, VkDescriptorType type) -> VkWriteDescriptorSet& {
        VkWriteDescriptorSet& w = writes.emplace_back();
        w = {};
        w.sType = VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET;
        w.dstSet = b.set;
        w.dstBinding = binding;
        w.descriptorCount = 1;
        w.descriptorType = type;
        return w;
    };
    writes.reserve(9);
    write(L::BINDING_HOST_DEPTH, kSampled).pImageInfo = &images[0];
    write(L::BINDING_HOST_NORMAL, kSampled).pImageInfo = &images[1];
    write(L::BINDING_HOST_LIGHT, kStorage).pImageInfo = &images[2];
    write(L::BINDING_CORNER_IMAGE, kCornerImage).pImageInfo = &images[3];
    for (int i = 0; i < 5; ++i) write(buffer_bindings[i], kTexel).pTexelBufferView = &buffers[i];
    vkUpdateDescriptorSets(context.device(), std::uint32_t(writes.size()), writes.data(), 0, nullptr);
    impl_->live.push_back(b);
    return b;
}

void HostLighting::unbind(HostLightingBinding& binding) {
    auto& live = impl_->live;
    const auto it = std::find_if(live.begin(), live.end(),
                                 [&](const HostLightingBinding& b) { return binding.set && b.set == binding.set; });
    if (it != live.end()) {
        impl_->free(*it);
        live.erase(it);
    }
    binding = HostLightingBinding{};
}

Result<void> HostLighting::record(VkCommandBuffer cmd, const HostLightingBinding& binding, const GpuAdf& adf,
                                  const glm::mat4& view, const glm::mat4& projection,
                                  const HostLightingOptions& options, std::span<const TraceInstance> instances) const {
    if (!binding.set) return Error{"the host-lighting binding is empty", ErrorKind::invalid_argument};
    if (binding.mode != adf.mode || binding.upload_id != adf.upload_id)
        return Error{"the host-lighting binding was made for another ADF (bind again after every upload)",
                     ErrorKind::invalid_argument};
    if (Result<void> s = validate(options); !s) return s;
    if (instances.empty() || instances.size() > binding.max_instances)
        return Error{std::to_string(instances.size()) + " instances: a host-lighting binding takes 1.." +
                         std::to_string(binding.max_instances) + " (HostLighting::bind's max_instances)",
                     ErrorKind::limit};
    // The camera checks of the tracer (a perspective camera, finite and invertible); the instance
    // records' camera-dependent texels are not read by this pass.
    auto camera = trace_camera(view, projection);
    if (!camera) return camera.error();
    const glm::dmat4 inverse = glm::inverse(glm::dmat4(projection) * glm::dmat4(view));
    auto frame = plan_instances(adf, *camera, instances);
    if (!frame) return frame.error();

    L::HostLightParams params{};
    for (int c = 0; c < 4; ++c) params.inverse_view_projection[c] = glm::vec4(inverse[c]);
    float radius = options.occlusion_radius;
    if (radius == 0.0f)  // the tracer's radius in root units, of the largest instance
        for (std::size_t i = 0; i < instances.size(); ++i) {
            float world_per_root;
            std::memcpy(&world_per_root, &frame->records[i * L::INSTANCE_TEXELS + 10].w, sizeof world_per_root);
            radius = std::max(radius, L::OCCLUSION_RADIUS * world_per_root);
        }
    const float offset = options.shadow_offset > 0.0f ? options.shadow_offset : 0.01f * radius;
    params.light = glm::vec4(glm::normalize(options.light_direction), options.shadow_sharpness);
    params.extent = glm::vec4(radius, offset, 0.0f, 0.0f);
    const std::uint32_t walked = std::uint32_t(frame->bvh.size() / L::BVH_NODE_TEXELS + 1) / 2;  // BVH leaves
    params.size = glm::uvec4(binding.width, binding.height, walked,
                             (options.soft_shadows ? L::HOST_LIGHT_SHADOWS : 0u) |
                                 (options.ambient_occlusion ? L::HOST_LIGHT_OCCLUSION : 0u) |
                                 (binding.has_normal ? L::HOST_LIGHT_NORMALS : 0u));

    const BufferUpdate updates[] = {
        {binding.instances.buffer, frame->records.data(), frame->records.size() * sizeof(glm::uvec4)},
        {binding.bvh.buffer, frame->bvh.data(), frame->bvh.size() * sizeof(glm::uvec4)}};
    record_buffer_updates(cmd, updates);
    vkCmdBindPipeline(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, impl_->pipeline.pipeline(0, pipeline_variant(adf)));
    vkCmdBindDescriptorSets(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, impl_->pipeline.layout, 0, 1, &binding.set, 0,
                            nullptr);
    vkCmdPushConstants(cmd, impl_->pipeline.layout, VK_SHADER_STAGE_COMPUTE_BIT, 0, sizeof(params), &params);
    vkCmdDispatch(cmd, (binding.width + L::HOST_LIGHT_WORKGROUP_X - 1) / L::HOST_LIGHT_WORKGROUP_X,
                  (binding.height + L::HOST_LIGHT_WORKGROUP_Y - 1) / L::HOST_LIGHT_WORKGROUP_Y, 1);
    return success();
}

}  // namespace vkadf
