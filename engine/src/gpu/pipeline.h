// Compute pipelines from the SPIR-V compiled at build time, specialised by reconstruction mode
// gradient format, tracer pass, corner path and frame source (layout.h: SPEC_MODE, SPEC_GRADIENTS,
// SPEC_EFFECTS, SPEC_MISSES_ONLY, SPEC_CORNERS, SPEC_FRAME_FROM_BUFFER).
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include <vulkan/vulkan.h>

#include "shaders/layout.h"
#include "vkadf/gpu.h"

namespace vkadf {

// SPIR-V compiled at build time (shaders/CMakeLists.txt): one shader may come as several modules
// (the tracer: its colour target declared rgba8, or without a format).
struct SpirvModule {
    const std::uint32_t* code = nullptr;
    std::size_t bytes = 0;
};

struct ComputePipeline {
    VkDescriptorSetLayout set_layout = VK_NULL_HANDLE;
    VkPipelineLayout layout = VK_NULL_HANDLE;
    std::vector<VkShaderModule> modules;
    // Module m, variant v (pipeline_variant()) at m * PIPELINE_VARIANTS + v; made on demand.
    std::vector<VkPipeline> pipelines;
    VkPipeline pipeline(std::uint32_t module, std::uint32_t variant) const {
        return pipelines[module * layout::PIPELINE_VARIANTS + variant];
    }
    std::size_t made() const;  // pipelines created so far
};

// The pipeline an uploaded ADF is traced or probed with; effects: shadows or occlusion on;
// misses_only: the tracer's variant that writes misses without tracing; frame_from_buffer: the
// tracer of replayable frames (layout.h).
inline std::uint32_t pipeline_variant(const GpuAdf& adf, bool effects = false, bool misses_only = false,
                                      bool frame_from_buffer = false) {
    return std::uint32_t(adf.mode) +
           layout::MODE_COUNT *
               (std::uint32_t(adf.gradients) + 2u * (effects ? 1u : 0u) + 4u * (misses_only ? 1u : 0u) +
                8u * std::uint32_t(adf.corner_path) + 16u * (frame_from_buffer ? 1u : 0u));
}

// The layouts and shader modules of one shader; its pipelines are made by ensure_variant, for
// the variants in use only (llvmpipe compiles each for a while and keeps the code). `bindings`
// are the descriptor types of bindings 0..N-1 (kUnusedBinding: a number the shader leaves out).
inline constexpr VkDescriptorType kUnusedBinding = VK_DESCRIPTOR_TYPE_MAX_ENUM;
Result<ComputePipeline> create_compute_pipeline(Context& context, const std::vector<SpirvModule>& modules,
                                                const std::vector<VkDescriptorType>& bindings,
                                                std::uint32_t push_constant_bytes);
Result<void> ensure_variant(Context& context, ComputePipeline& pipeline, std::uint32_t module, std::uint32_t variant);
void destroy_compute_pipeline(Context& context, ComputePipeline& pipeline);

}  // namespace vkadf
