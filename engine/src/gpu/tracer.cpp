#include "vkadf/tracer.h"

#include <cmath>
#include <cstring>

#include "gpu/pipeline.h"
#include "gpu/resources.h"
#include "shaders/layout.h"
#include "trace_comp.h"

namespace vkadf {

namespace L = layout;

struct Tracer::Impl {
    Context* context = nullptr;
    ComputePipeline pipeline;
    VkDescriptorPool pool = VK_NULL_HANDLE;
    VkSampler sampler = VK_NULL_HANDLE;
    ~Impl() {
        if (!context) return;
        VkDevice device = context->device();
        if (pool) vkDestroyDescriptorPool(device, pool, context->allocator());
        destroy_sampler(*context, sampler);
        destroy_compute_pipeline(*context, pipeline);
    }
};

// Bindings ahead of any images: how many sets one tracer can hold at once (one per frame
// in flight and per ADF is typical).
constexpr std::uint32_t kMaxBindings = 64;

Status validate(const TraceOptions& options) {
    if (options.max_steps < 1 || options.max_steps > 0xFFFF)
        return Error{"max steps must be in 1..65535"};
    if (!std::isfinite(options.hit_epsilon) || !(options.hit_epsilon > 0.0f) || options.hit_epsilon > 0.01f)
        return Error{"hit epsilon must be in (0, 0.01] of the root side"};
    if (!std::isfinite(options.step_scale) || !(options.step_scale > 0.0f) || options.step_scale > 1.0f)
        return Error{"step scale must be in (0, 1]"};
    if (std::uint32_t(options.view) > L::VIEW_STEPS_HEATMAP) return Error{"unknown view"};
    return success();
}

Tracer::Tracer(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Tracer::~Tracer() = default;

Result<std::unique_ptr<Tracer>> Tracer::create(Context& context) {
    auto impl = std::make_unique<Impl>();
    impl->context = &context;
    const std::vector<VkDescriptorType> bindings = {
        VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER,
        VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER, VK_DESCRIPTOR_TYPE_STORAGE_IMAGE,
        VK_DESCRIPTOR_TYPE_STORAGE_IMAGE, VK_DESCRIPTOR_TYPE_STORAGE_IMAGE,
        VK_DESCRIPTOR_TYPE_STORAGE_IMAGE};
    auto pipeline = create_compute_pipeline(context, trace_comp_spirv, sizeof(trace_comp_spirv), bindings,
                                            sizeof(L::TraceParams));
    if (!pipeline) return Error{"cannot create the tracer: " + pipeline.message()};
    impl->pipeline = pipeline.value();

    auto sampler = create_nearest_sampler(context);
    if (!sampler) return sampler.error();
    impl->sampler = sampler.value();

    VkDescriptorPoolSize sizes[] = {
        {VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, 2 * kMaxBindings},
        {VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER, kMaxBindings},
        {VK_DESCRIPTOR_TYPE_STORAGE_IMAGE, 4 * kMaxBindings},
    };
    VkDescriptorPoolCreateInfo pool_info{};
    pool_info.sType = VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO;
    pool_info.flags = VK_DESCRIPTOR_POOL_CREATE_FREE_DESCRIPTOR_SET_BIT;
    pool_info.maxSets = kMaxBindings;
    pool_info.poolSizeCount = 3;
    pool_info.pPoolSizes = sizes;
    if (Status s = vk_check(vkCreateDescriptorPool(context.device(), &pool_info, context.allocator(), &impl->pool),
                            "vkCreateDescriptorPool (tracer)");
        !s)
        return s.error();
    return std::unique_ptr<Tracer>(new Tracer(std::move(impl)));
}

Result<TraceBinding> Tracer::bind(const GpuAdf& adf, const TraceTargets& targets) {
    if (!adf.nodes.buffer || !adf.leaves.buffer || !adf.corners.view)
        return Error{"cannot bind an ADF that is not uploaded"};
    if (!targets.colour || !targets.depth || !targets.normal || !targets.stats)
        return Error{"every trace target needs an image view (colour, depth, normal, stats)"};
    if (targets.width == 0 || targets.height == 0 || targets.width > kMaxImageSide || targets.height > kMaxImageSide)
        return Error{"trace targets must be 1.." + std::to_string(kMaxImageSide) + " pixels on each side"};
    VkDevice device = impl_->context->device();
    VkDescriptorSetAllocateInfo alloc{};
    alloc.sType = VK_STRUCTURE_TYPE_DESCRIPTOR_SET_ALLOCATE_INFO;
    alloc.descriptorPool = impl_->pool;
    alloc.descriptorSetCount = 1;
    alloc.pSetLayouts = &impl_->pipeline.set_layout;
    TraceBinding binding;
    if (Status s = vk_check(vkAllocateDescriptorSets(device, &alloc, &binding.set),
                            "vkAllocateDescriptorSets (more than 64 trace bindings alive?)");
        !s)
        return s.error();

    VkDescriptorBufferInfo nodes{adf.nodes.buffer, 0, VK_WHOLE_SIZE};
    VkDescriptorBufferInfo leaves{adf.leaves.buffer, 0, VK_WHOLE_SIZE};
    VkDescriptorImageInfo corners{impl_->sampler, adf.corners.view, VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL};
    VkDescriptorImageInfo images[4] = {{VK_NULL_HANDLE, targets.colour, VK_IMAGE_LAYOUT_GENERAL},
                                       {VK_NULL_HANDLE, targets.depth, VK_IMAGE_LAYOUT_GENERAL},
                                       {VK_NULL_HANDLE, targets.normal, VK_IMAGE_LAYOUT_GENERAL},
                                       {VK_NULL_HANDLE, targets.stats, VK_IMAGE_LAYOUT_GENERAL}};
    VkWriteDescriptorSet writes[7] = {};
    for (std::uint32_t i = 0; i < 7; ++i) {
        writes[i].sType = VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET;
        writes[i].dstSet = binding.set;
        writes[i].dstBinding = i;
        writes[i].descriptorCount = 1;
    }
    writes[L::BINDING_NODES].descriptorType = VK_DESCRIPTOR_TYPE_STORAGE_BUFFER;
    writes[L::BINDING_NODES].pBufferInfo = &nodes;
    writes[L::BINDING_LEAVES].descriptorType = VK_DESCRIPTOR_TYPE_STORAGE_BUFFER;
    writes[L::BINDING_LEAVES].pBufferInfo = &leaves;
    writes[L::BINDING_CORNERS].descriptorType = VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER;
    writes[L::BINDING_CORNERS].pImageInfo = &corners;
    for (std::uint32_t i = 0; i < 4; ++i) {
        writes[L::BINDING_COLOUR + i].descriptorType = VK_DESCRIPTOR_TYPE_STORAGE_IMAGE;
        writes[L::BINDING_COLOUR + i].pImageInfo = &images[i];
    }
    vkUpdateDescriptorSets(device, 7, writes, 0, nullptr);
    binding.mode = adf.mode;
    binding.width = targets.width;
    binding.height = targets.height;
    return binding;
}

void Tracer::unbind(TraceBinding& binding) {
    if (binding.set) vkFreeDescriptorSets(impl_->context->device(), impl_->pool, 1, &binding.set);
    binding.set = VK_NULL_HANDLE;
}

Status Tracer::record(VkCommandBuffer cmd, const TraceBinding& binding, const GpuAdf& adf,
                      const Camera& camera, const TraceOptions& options) const {
    if (!binding.set) return Error{"the trace binding is empty"};
    if (binding.mode != adf.mode) return Error{"the trace binding was made for another ADF"};
    if (Status s = validate(camera); !s) return s;
    if (Status s = validate(options); !s) return s;

    const RayFrame frame = ray_frame(camera, int(binding.width), int(binding.height));
    L::TraceParams params{};
    params.eye = glm::vec4(frame.origin, frame.tan_half_fov);
    params.forward = glm::vec4(frame.forward, frame.aspect);
    params.right = glm::vec4(frame.right, options.hit_epsilon);
    params.up = glm::vec4(frame.up, options.step_scale);
    params.root = glm::vec4(glm::vec3(adf.root_min), float(adf.root_size));
    params.size = glm::uvec4(binding.width, binding.height, options.max_steps, std::uint32_t(options.view));
    const std::uint32_t outputs = (options.depth ? L::OUTPUT_DEPTH : 0u) | (options.normal ? L::OUTPUT_NORMAL : 0u) |
                                  (options.stats ? L::OUTPUT_STATS : 0u);
    params.options = glm::uvec4(outputs, adf.max_level, 0u, 0u);

    vkCmdBindPipeline(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, impl_->pipeline.pipelines[std::uint32_t(adf.mode)]);
    vkCmdBindDescriptorSets(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, impl_->pipeline.layout, 0, 1, &binding.set, 0,
                            nullptr);
    vkCmdPushConstants(cmd, impl_->pipeline.layout, VK_SHADER_STAGE_COMPUTE_BIT, 0, sizeof(params), &params);
    vkCmdDispatch(cmd, (binding.width + L::TRACE_WORKGROUP_X - 1) / L::TRACE_WORKGROUP_X,
                  (binding.height + L::TRACE_WORKGROUP_Y - 1) / L::TRACE_WORKGROUP_Y, 1);
    return success();
}

}  // namespace vkadf
