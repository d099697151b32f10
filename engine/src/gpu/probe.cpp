#include "gpu/probe.h"

#include <algorithm>
#include <cstring>

#include "gpu/pipeline.h"
#include "gpu/context_internal.h"
#include "gpu/resources.h"
#include "probe_comp.h"
#include "shaders/layout.h"

namespace vkadf {

namespace L = layout;

Result<ProbeResults> probe_field(Context& context, const GpuAdf& adf, const std::vector<glm::vec3>& points) {
    if (points.empty()) return ProbeResults{};
    VkDevice device = context.device();
    std::vector<VkDescriptorType> types(L::BINDING_CORNER_IMAGE + 1, kUnusedBinding);
    types[L::BINDING_PROBE_POINTS] = types[L::BINDING_PROBE_RESULTS] = types[L::BINDING_PROBE_CELLS] =
        VK_DESCRIPTOR_TYPE_STORAGE_BUFFER;
    types[L::BINDING_NODES] = types[L::BINDING_BUCKETS] = types[L::BINDING_CORNERS] =
        VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER;
    types[L::BINDING_CORNER_IMAGE] = VK_DESCRIPTOR_TYPE_SAMPLED_IMAGE;
    auto pipeline =
        create_compute_pipeline(context, {{probe_comp_spirv, sizeof(probe_comp_spirv)}}, types, sizeof(L::ProbeParams));
    if (!pipeline) return pipeline.error();
    ComputePipeline p = pipeline.value();
    if (Result<void> s = ensure_variant(context, p, 0, pipeline_variant(adf)); !s) {
        destroy_compute_pipeline(context, p);
        return s.error();
    }
    VkDescriptorPool pool = VK_NULL_HANDLE;
    HostBuffer input, output, nodes;
    auto cleanup = [&] {
        destroy_host_buffer(context, input);
        destroy_host_buffer(context, output);
        destroy_host_buffer(context, nodes);
        if (pool) vkDestroyDescriptorPool(device, pool, context.allocator());
        destroy_compute_pipeline(context, p);
    };
    auto fail = [&](const Result<void>& s) -> Result<ProbeResults> {
        cleanup();
        return s.error();
    };

    const VkDeviceSize n = points.size();
    auto in = create_host_buffer(context, n * 16, VK_BUFFER_USAGE_STORAGE_BUFFER_BIT, "probe points");
    if (!in) return fail(in.error());
    input = in.value();
    auto out = create_host_buffer(context, n * 16, VK_BUFFER_USAGE_STORAGE_BUFFER_BIT, "probe results");
    if (!out) return fail(out.error());
    output = out.value();
    auto leaf = create_host_buffer(context, n * 16, VK_BUFFER_USAGE_STORAGE_BUFFER_BIT, "probe leaves");
    if (!leaf) return fail(leaf.error());
    nodes = leaf.value();
    auto* dst = static_cast<glm::vec4*>(input.mapped);
    for (std::size_t i = 0; i < points.size(); ++i) dst[i] = glm::vec4(points[i], 1.0f);

    VkDescriptorPoolSize sizes[] = {{VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, 3},
                                    {VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER, 3},
                                    {VK_DESCRIPTOR_TYPE_SAMPLED_IMAGE, 1}};
    VkDescriptorPoolCreateInfo pool_info{};
    pool_info.sType = VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO;
    pool_info.maxSets = 1;
    pool_info.poolSizeCount = 3;
    pool_info.pPoolSizes = sizes;
    if (Result<void> st =
            vk_check(vkCreateDescriptorPool(device, &pool_info, context.allocator(), &pool), "probe pool");
        !st)
        return fail(st);
    VkDescriptorSetAllocateInfo alloc{};
    alloc.sType = VK_STRUCTURE_TYPE_DESCRIPTOR_SET_ALLOCATE_INFO;
    alloc.descriptorPool = pool;
    alloc.descriptorSetCount = 1;
    alloc.pSetLayouts = &p.set_layout;
    VkDescriptorSet set = VK_NULL_HANDLE;
    if (Result<void> st = vk_check(vkAllocateDescriptorSets(device, &alloc, &set), "probe set"); !st) return fail(st);

    const VkBufferView views[3] = {adf.nodes.view, adf.buckets.view, adf.corners.view};
    const std::uint32_t view_bindings[3] = {L::BINDING_NODES, L::BINDING_BUCKETS, L::BINDING_CORNERS};
    VkDescriptorBufferInfo buffers[3] = {{input.buffer.buffer, 0, VK_WHOLE_SIZE},
                                         {output.buffer.buffer, 0, VK_WHOLE_SIZE},
                                         {nodes.buffer.buffer, 0, VK_WHOLE_SIZE}};
    const std::uint32_t buffer_bindings[3] = {L::BINDING_PROBE_POINTS, L::BINDING_PROBE_RESULTS,
                                              L::BINDING_PROBE_CELLS};
    const VkDescriptorImageInfo corner_image{VK_NULL_HANDLE, adf.corner_image.view,
                                             VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL};
    VkWriteDescriptorSet writes[7] = {};
    writes[6].sType = VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET;
    writes[6].dstSet = set;
    writes[6].descriptorCount = 1;
    writes[6].dstBinding = L::BINDING_CORNER_IMAGE;
    writes[6].descriptorType = VK_DESCRIPTOR_TYPE_SAMPLED_IMAGE;
    writes[6].pImageInfo = &corner_image;
    for (int i = 0; i < 6; ++i) {
        writes[i].sType = VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET;
        writes[i].dstSet = set;
        writes[i].descriptorCount = 1;
        if (i < 3) {
            writes[i].dstBinding = view_bindings[i];
            writes[i].descriptorType = VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER;
            writes[i].pTexelBufferView = &views[i];
        } else {
            writes[i].dstBinding = buffer_bindings[i - 3];
            writes[i].descriptorType = VK_DESCRIPTOR_TYPE_STORAGE_BUFFER;
            writes[i].pBufferInfo = &buffers[i - 3];
        }
    }
    vkUpdateDescriptorSets(device, 7, writes, 0, nullptr);

    L::ProbeParams params{};
    params.root = glm::vec4(glm::vec3(adf.adfs[0].root_min), float(adf.adfs[0].root_size));
    params.count = glm::uvec4(std::uint32_t(n), 0, 0, 0);
    Result<void> run = submit_and_wait(context, [&](VkCommandBuffer cmd) {
        vkCmdBindPipeline(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, p.pipeline(0, pipeline_variant(adf)));
        vkCmdBindDescriptorSets(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, p.layout, 0, 1, &set, 0, nullptr);
        // The workgroups in dispatches of at most the device's count; they write disjoint points.
        const std::uint64_t groups = (n + L::PROBE_WORKGROUP - 1) / L::PROBE_WORKGROUP;
        const std::uint64_t max_groups = context.properties().limits.maxComputeWorkGroupCount[0];
        for (std::uint64_t first = 0; first < groups; first += max_groups) {
            params.count.y = std::uint32_t(first * L::PROBE_WORKGROUP);
            vkCmdPushConstants(cmd, p.layout, VK_SHADER_STAGE_COMPUTE_BIT, 0, sizeof(params), &params);
            vkCmdDispatch(cmd, std::uint32_t(std::min(max_groups, groups - first)), 1, 1);
        }
        for (VkBuffer b : {output.buffer.buffer, nodes.buffer.buffer})
            buffer_barrier(cmd, b, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_ACCESS_SHADER_WRITE_BIT,
                           VK_PIPELINE_STAGE_HOST_BIT, VK_ACCESS_HOST_READ_BIT);
    });
    if (!run) return fail(run);
    ProbeResults results;
    results.values.resize(n);
    results.leaf_cells.resize(n);
    std::memcpy(results.values.data(), output.mapped, n * 16);
    std::memcpy(results.leaf_cells.data(), nodes.mapped, n * 16);
    cleanup();
    return results;
}

}  // namespace vkadf
