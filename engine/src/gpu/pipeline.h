// Compute pipelines from the SPIR-V compiled at build time, specialised by reconstruction mode.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include <vulkan/vulkan.h>

#include "shaders/layout.h"
#include "vkadf/gpu.h"

namespace vkadf {

struct ComputePipeline {
    VkDescriptorSetLayout set_layout = VK_NULL_HANDLE;
    VkPipelineLayout layout = VK_NULL_HANDLE;
    VkPipeline pipelines[layout::MODE_COUNT] = {};  // indexed by Mode
};

// One pipeline per mode from one shader. `bindings` are the descriptor types of bindings 0..N-1.
Result<ComputePipeline> create_compute_pipeline(Context& context, const std::uint32_t* spirv,
                                                std::size_t spirv_bytes,
                                                const std::vector<VkDescriptorType>& bindings,
                                                std::uint32_t push_constant_bytes);
void destroy_compute_pipeline(Context& context, ComputePipeline& pipeline);

}  // namespace vkadf
