#include "gpu/pipeline.h"

#include "gpu/context_internal.h"
#include "gpu/resources.h"
#include "shaders/layout.h"

namespace vkadf {

std::size_t ComputePipeline::made() const {
    std::size_t n = 0;
    for (VkPipeline p : pipelines) n += p != VK_NULL_HANDLE;
    return n;
}

Result<ComputePipeline> create_compute_pipeline(Context& context, const std::vector<SpirvModule>& modules,
                                                const std::vector<VkDescriptorType>& bindings,
                                                std::uint32_t push_constant_bytes) {
    VkDevice device = context.device();
    ComputePipeline p;
    auto fail = [&](Result<void> s) -> Result<ComputePipeline> {
        destroy_compute_pipeline(context, p);
        return s.error();
    };

    std::vector<VkDescriptorSetLayoutBinding> layout_bindings;
    for (std::uint32_t i = 0; i < bindings.size(); ++i)
        if (bindings[i] != kUnusedBinding)
            layout_bindings.push_back({i, bindings[i], 1, VK_SHADER_STAGE_COMPUTE_BIT, nullptr});
    VkDescriptorSetLayoutCreateInfo set_info{};
    set_info.sType = VK_STRUCTURE_TYPE_DESCRIPTOR_SET_LAYOUT_CREATE_INFO;
    set_info.bindingCount = std::uint32_t(layout_bindings.size());
    set_info.pBindings = layout_bindings.data();
    if (Result<void> s = vk_check(vkCreateDescriptorSetLayout(device, &set_info, context.allocator(), &p.set_layout),
                                  "vkCreateDescriptorSetLayout");
        !s)
        return fail(s);

    VkPushConstantRange range{VK_SHADER_STAGE_COMPUTE_BIT, 0, push_constant_bytes};
    VkPipelineLayoutCreateInfo layout_info{};
    layout_info.sType = VK_STRUCTURE_TYPE_PIPELINE_LAYOUT_CREATE_INFO;
    layout_info.setLayoutCount = 1;
    layout_info.pSetLayouts = &p.set_layout;
    layout_info.pushConstantRangeCount = 1;
    layout_info.pPushConstantRanges = &range;
    if (Result<void> s = vk_check(vkCreatePipelineLayout(device, &layout_info, context.allocator(), &p.layout),
                                  "vkCreatePipelineLayout");
        !s)
        return fail(s);

    for (const SpirvModule& spirv : modules) {
        VkShaderModuleCreateInfo module_info{};
        module_info.sType = VK_STRUCTURE_TYPE_SHADER_MODULE_CREATE_INFO;
        module_info.codeSize = spirv.bytes;
        module_info.pCode = spirv.code;
        VkShaderModule module = VK_NULL_HANDLE;
        if (Result<void> s = vk_check(vkCreateShaderModule(device, &module_info, context.allocator(), &module),
                                      "vkCreateShaderModule");
            !s)
            return fail(s);
        p.modules.push_back(module);
    }
    p.pipelines.assign(modules.size() * layout::PIPELINE_VARIANTS, VK_NULL_HANDLE);
    return p;
}

Result<void> ensure_variant(Context& context, ComputePipeline& p, std::uint32_t module, std::uint32_t variant) {
    if (variant >= layout::PIPELINE_VARIANTS || module >= p.modules.size())
        return Error{"unknown pipeline variant", ErrorKind::internal};
    VkPipeline& made = p.pipelines[module * layout::PIPELINE_VARIANTS + variant];
    if (made) return success();
    // A bool specialization constant is a 32-bit VkBool32.
    const std::uint32_t constants[7] = {variant % layout::MODE_COUNT,
                                        (variant / layout::MODE_COUNT) % 2,
                                        (variant / (2 * layout::MODE_COUNT)) % 2,
                                        (variant / (4 * layout::MODE_COUNT)) % 2,
                                        context.internals().exact_halves ? 1u : 0u,
                                        (variant / (8 * layout::MODE_COUNT)) % 2,
                                        variant / (16 * layout::MODE_COUNT)};
    const VkSpecializationMapEntry entries[7] = {{layout::SPEC_MODE, 0, sizeof(std::uint32_t)},
                                                 {layout::SPEC_GRADIENTS, 4, sizeof(std::uint32_t)},
                                                 {layout::SPEC_EFFECTS, 8, sizeof(std::uint32_t)},
                                                 {layout::SPEC_MISSES_ONLY, 12, sizeof(std::uint32_t)},
                                                 {layout::SPEC_EXACT_HALVES, 16, sizeof(std::uint32_t)},
                                                 {layout::SPEC_CORNERS, 20, sizeof(std::uint32_t)},
                                                 {layout::SPEC_FRAME_FROM_BUFFER, 24, sizeof(std::uint32_t)}};
    VkSpecializationInfo spec{7, entries, sizeof(constants), constants};
    VkComputePipelineCreateInfo info{};
    info.sType = VK_STRUCTURE_TYPE_COMPUTE_PIPELINE_CREATE_INFO;
    info.stage.sType = VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO;
    info.stage.stage = VK_SHADER_STAGE_COMPUTE_BIT;
    info.stage.module = p.modules[module];
    info.stage.pName = "main";
    info.stage.pSpecializationInfo = &spec;
    info.layout = p.layout;
    return vk_check(
        vkCreateComputePipelines(context.device(), context.pipeline_cache(), 1, &info, context.allocator(), &made),
        "vkCreateComputePipelines");
}

void destroy_compute_pipeline(Context& context, ComputePipeline& p) {
    VkDevice device = context.device();
    for (VkPipeline pipeline : p.pipelines)
        if (pipeline) vkDestroyPipeline(device, pipeline, context.allocator());
    p.pipelines.clear();
    for (VkShaderModule module : p.modules) vkDestroyShaderModule(device, module, context.allocator());
    p.modules.clear();
    if (p.layout) vkDestroyPipelineLayout(device, p.layout, context.allocator());
    if (p.set_layout) vkDestroyDescriptorSetLayout(device, p.set_layout, context.allocator());
    p.layout = VK_NULL_HANDLE;
    p.set_layout = VK_NULL_HANDLE;
}

}  // namespace vkadf
