// Batch distance queries on the GPU: for each world point of a host buffer, the least world
// distance to the instances of a GpuAdf and the world gradient of the nearest one, for particles
// and collision. The C++ reference of the same quantity is query_reference().
//
// What a point gets, per instance (TraceInstance, as the tracer places it):
//  - value: the ADF's reconstruction at the point in its root units; outside the root cube the
//    value at the nearest boundary point plus the way there (an upper bound of the distance);
//  - world distance: the value times the instance's least world units per root unit. For a
//    rotation, translation and uniform scale (no mirror) that is the world distance. For any
//    other map (non-uniform scale, shear, mirror) the factor is the smallest singular value of the
//    ADF-to-world map, less 1e-6 of it, which bounds the world distance from below (what the
//    tracer steps by); outside the box that holds the instance's surface (its ADF's occupied
//    cells, mapped to the world) the way to that box is another lower bound, and the larger of
//    the two is taken;
//  - gradient: the exact world gradient of that world distance (the ADF's gradient through the
//    inverse transpose of the map, times the same factor; or the way to the box's): a unit vector
//    for similarities, not in general for the other maps (normalize it for a normal).
// A result is (distance, gradient) of the instance of least distance (the union of the instances'
// solids); only instances whose ADF holds surface cells are queried (an ADF without any has
// nothing to collide with). With none, the distance is +inf and the gradient 0. A point with a
// NaN or infinite coordinate gets NaN in all four components (the others are unaffected).
// Points are mapped to root units with compensated float arithmetic (shaders/scene.glsl), so that
// they land where the exact map of the record's float coefficients puts them: near the surface
// the results agree with query_reference() to about 1e-6 of the finest cell (tests/test_query.cpp).
//
// Synchronisation contract of Query::record (checked by the validation layer in the tests):
//  - before: the host's writes to the points buffer are made available to
//    VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT / VK_ACCESS_SHADER_READ_BIT and earlier accesses to the
//    results buffer to COMPUTE_SHADER / SHADER_WRITE, by the host's own barrier (a host write to
//    mapped memory before the submit needs none); the GpuAdf is as upload_adf() left it. The
//    command buffer is from the context's queue family, outside a render pass.
//  - during: record() writes the instance records and their BVH into the binding's own buffers
//    (vkCmdUpdateBuffer) between an execution barrier COMPUTE_SHADER -> TRANSFER and a
//    TRANSFER_WRITE -> SHADER_READ barrier on those buffers; then vkCmdDispatch, more than one only
//    past maxComputeWorkGroupCount[0] x 64 points, with COMPUTE_SHADER / SHADER_WRITE memory
//    barriers between them. They read points [0, count) and write results [0, count), nothing else.
//  - after: the host inserts a barrier from COMPUTE_SHADER / SHADER_WRITE to whatever reads the
//    results next (VK_PIPELINE_STAGE_HOST_BIT / VK_ACCESS_HOST_READ_BIT to map them).
// record() compiles nothing and allocates nothing on the device: pipelines are made by
// Query::create, prepare() and bind(), the descriptor set and buffers by bind().
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include <glm/glm.hpp>
#include <vulkan/vulkan.h>

#include "vkadf/adf.h"
#include "vkadf/gpu.h"
#include "vkadf/tracer.h"

namespace vkadf {

// Bytes per point (vec4: world x, y, z, w unused) and per result (vec4: distance, gradient xyz).
inline constexpr VkDeviceSize kQueryPointBytes = 16, kQueryResultBytes = 16;

// What a query pipeline is compiled for: the ADF's reconstruction, gradient format and corner path.
struct QueryKind {
    Mode mode = Mode::pseudo_tricubic;
    Gradients gradients = Gradients::oct16;
    CornerPath corners = CornerPath::hash;
    bool operator==(const QueryKind&) const = default;
};
QueryKind query_kind(const GpuAdf& adf);

struct QueryCreateInfo {
    std::vector<QueryKind> prepare;   // compiled by create(), so that nothing compiles later
    std::uint32_t max_bindings = 16;  // bindings alive at once, at most (1..65536)
};

// The host's storage buffers (VK_BUFFER_USAGE_STORAGE_BUFFER_BIT), read and written from offset
// 0; their sizes in bytes as the host created them (Vulkan cannot be asked), at most the
// device's maxStorageBufferRange each. A binding takes up to min(points, results) / 16 points.
struct QueryBuffers {
    VkBuffer points = VK_NULL_HANDLE;
    VkDeviceSize points_bytes = 0;
    VkBuffer results = VK_NULL_HANDLE;
    VkDeviceSize results_bytes = 0;
    // Set where the host also made the points buffer with VK_BUFFER_USAGE_UNIFORM_TEXEL_BUFFER_BIT:
    // the query then reads the points through a texel view of its own (R32G32B32A32_UINT, the
    // same bytes), which lavapipe does with less work than a storage buffer's loads
    // (docs/benchmarks.md, "Queries"), and a binding holds at most maxTexelBufferElements points.
    // The results are the same bits either way.
    bool points_texel_view = false;
};

// A descriptor set tying one GpuAdf to one pair of host buffers, and the small buffers record()
// writes the instances to. Give it back with Query::unbind (the Query frees any left when it goes).
struct QueryBinding {
    VkDescriptorSet set = VK_NULL_HANDLE;
    GpuBuffer instances;  // the instance records and
    GpuBuffer bvh;        // the BVH of their bounds (shaders/layout.h, "Scenes"), written by record()
    std::uint32_t max_instances = 1;
    std::uint64_t max_points = 0;                // the most points record() may be given with this binding
    VkBufferView point_texels = VK_NULL_HANDLE;  // with QueryBuffers::points_texel_view: bind()'s view
    QueryKind kind;
    std::uint64_t upload_id = 0;  // the GpuAdf it was made for
};

class Query {
public:
    static Result<std::unique_ptr<Query>> create(Context& context, const QueryCreateInfo& info = {});
    ~Query();
    Query(const Query&) = delete;
    Query& operator=(const Query&) = delete;

    // Compiles the kind's pipelines not yet made: for points in a storage buffer and through a
    // texel view, each for one instance and for more; bind() compiles what its binding needs.
    Result<void> prepare(const QueryKind& kind);
    bool prepared(const QueryKind& kind) const;

    // Checks the buffers and prepares the ADF's kind if needed. max_instances: the most
    // instances record() may be given with this binding.
    Result<QueryBinding> bind(const GpuAdf& adf, const QueryBuffers& buffers, std::uint32_t max_instances = 1);
    void unbind(QueryBinding& binding);
    std::uint32_t live_bindings() const;

    // Records the query of points [0, count) (see the synchronisation contract above); count 0
    // records nothing. The instances are checked as the tracer checks them (ADF indices,
    // finite, affine and not singular transforms): an error records nothing.
    Result<void> record(VkCommandBuffer cmd, const QueryBinding& binding, const GpuAdf& adf,
                        std::span<const TraceInstance> instances, std::uint64_t count) const;

    struct Impl;

private:
    explicit Query(std::unique_ptr<Impl> impl);
    std::unique_ptr<Impl> impl_;
};

// The whole query, blocking, for tools and tests: host-visible buffers of its own (in batches of
// what maxStorageBufferRange allows), bind, record, submit to the context's queue and wait. With
// more than one instance it sends the points in Morton order (the results come back in theirs). Like
// upload_adf it submits, so it must not run while another thread submits to the same queue.
Result<std::vector<glm::vec4>> query_points(Context& context, Query& query, const GpuAdf& adf,
                                            std::span<const TraceInstance> instances,
                                            std::span<const glm::vec3> points);

// The C++ reference of the same results, on all cores: vkadf::sample's reconstruction, at the
// point in root units that the instance's world-to-root map gives exactly with the coefficients
// rounded to float as the GPU holds them (rounded to float once; the GPU computes the same point
// with compensated float arithmetic); everything after in double. adfs: the ADFs uploaded, in
// upload order. nearest, if given, receives each point's nearest instance (kNoInstance for none).
inline constexpr std::uint32_t kNoInstance = 0xFFFFFFFFu;
Result<std::vector<glm::vec4>> query_reference(std::span<const Adf> adfs, std::span<const TraceInstance> instances,
                                               std::span<const glm::vec3> points,
                                               std::vector<std::uint32_t>* nearest = nullptr);

}  // namespace vkadf
