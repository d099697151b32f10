#include "vkadf/query.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <string>
#include <utility>

#include <glm/gtc/bitfield.hpp>

#include "gpu/context_internal.h"
#include "gpu/frame_plan.h"
#include "gpu/instance_buffers.h"
#include "gpu/pipeline.h"
#include "gpu/resources.h"
#include "query_comp.h"
#include "query_one_comp.h"
#include "query_texel_comp.h"
#include "query_texel_one_comp.h"
#include "shaders/layout.h"

namespace vkadf {

namespace L = layout;

namespace {

constexpr std::uint32_t kMaxBindingsLimit = 65536;
constexpr VkDescriptorType kTexel = VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER,
                           kStorage = VK_DESCRIPTOR_TYPE_STORAGE_BUFFER,
                           kCornerImage = VK_DESCRIPTOR_TYPE_SAMPLED_IMAGE;
// By binding number (shaders/layout.h): the ADF, points, results, the points as texels (a binding
// writes one of the two, the other its modules do not use), the instances and their BVH, the ADF's
// corner image.
constexpr VkDescriptorType kQueryBindings[] = {kTexel, kTexel,         kTexel,         kStorage,       kStorage,
                                               kTexel, kUnusedBinding, kUnusedBinding, kUnusedBinding, kTexel,
                                               kTexel, kUnusedBinding, kCornerImage};
constexpr std::uint32_t kQueryTexelBuffers = 5, kQueryStorageBuffers = 2;
static_assert(L::BINDING_CORNER_IMAGE == 12 && L::BINDING_QUERY_POINT_TEXELS == 5);
constexpr VkFormat kPointTexelFormat = VK_FORMAT_R32G32B32A32_UINT;  // a point's 16 bytes, as they are

// The modules of query.comp (shaders/CMakeLists.txt), in this order: points from a storage buffer
// or through a texel view, each for any number of instances or for one.
std::uint32_t query_module(bool point_texels, bool one_instance) {
    return (point_texels ? 2u : 0u) + (one_instance ? 1u : 0u);
}

std::uint32_t kind_variant(const QueryKind& kind) {
    GpuAdf adf;
    adf.mode = kind.mode;
    adf.gradients = kind.gradients;
    adf.corner_path = kind.corners;
    return pipeline_variant(adf);
}

bool known(const QueryKind& kind) {
    return is_known_mode(std::uint32_t(kind.mode)) && std::uint32_t(kind.gradients) <= 1 &&
           std::uint32_t(kind.corners) <= std::uint32_t(CornerPath::image);
}

}  // namespace

QueryKind query_kind(const GpuAdf& adf) { return QueryKind{adf.mode, adf.gradients, adf.corner_path}; }

struct Query::Impl {
    Context* context = nullptr;
    ComputePipeline pipeline;
    VkDescriptorPool pool = VK_NULL_HANDLE;
    std::uint32_t max_bindings = 0;
    struct Live {
        VkDescriptorSet set;
        GpuBuffer instances, bvh;
        VkBufferView point_texels;
    };
    void destroy(Live& binding) const {
        for (GpuBuffer* buffer : {&binding.instances, &binding.bvh}) destroy_buffer(*context, *buffer);
        if (binding.point_texels) vkDestroyBufferView(context->device(), binding.point_texels, context->allocator());
    }
    std::vector<Live> live;  // freed with the query if the host forgets them
    ~Impl() {
        if (!context) return;
        for (Live& binding : live) destroy(binding);
        if (pool) vkDestroyDescriptorPool(context->device(), pool, context->allocator());
        destroy_compute_pipeline(*context, pipeline);
    }
};

Query::Query(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Query::~Query() = default;

Result<std::unique_ptr<Query>> Query::create(Context& context, const QueryCreateInfo& info) {
    if (info.max_bindings < 1 || info.max_bindings > kMaxBindingsLimit)
        return Error{"QueryCreateInfo::max_bindings must be in 1.." + std::to_string(kMaxBindingsLimit),
                     ErrorKind::invalid_argument};
    auto impl = std::make_unique<Impl>();
    impl->context = &context;
    const std::vector<VkDescriptorType> bindings(std::begin(kQueryBindings), std::end(kQueryBindings));
    auto pipeline = create_compute_pipeline(context,
                                            {{query_comp_spirv, sizeof(query_comp_spirv)},
                                             {query_one_comp_spirv, sizeof(query_one_comp_spirv)},
                                             {query_texel_comp_spirv, sizeof(query_texel_comp_spirv)},
                                             {query_texel_one_comp_spirv, sizeof(query_texel_one_comp_spirv)}},
                                            bindings, sizeof(L::QueryParams));
    if (!pipeline)
        return Error{"cannot create the query: " + pipeline.message(), pipeline.error().kind,
                     pipeline.error().vk_result};
    impl->pipeline = pipeline.value();
    const VkDescriptorPoolSize sizes[] = {{kTexel, (kQueryTexelBuffers + 1) * info.max_bindings},
                                          {kStorage, kQueryStorageBuffers * info.max_bindings},
                                          {kCornerImage, info.max_bindings}};
    VkDescriptorPoolCreateInfo pool_info{};
    pool_info.sType = VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO;
    pool_info.flags = VK_DESCRIPTOR_POOL_CREATE_FREE_DESCRIPTOR_SET_BIT;
    pool_info.maxSets = info.max_bindings;
    pool_info.poolSizeCount = std::uint32_t(std::size(sizes));
    pool_info.pPoolSizes = sizes;
    if (Result<void> s =
            vk_check(vkCreateDescriptorPool(context.device(), &pool_info, context.allocator(), &impl->pool),
                     "vkCreateDescriptorPool (query)");
        !s)
        return s.error();
    impl->max_bindings = info.max_bindings;
    std::unique_ptr<Query> query(new Query(std::move(impl)));
    for (const QueryKind& kind : info.prepare)
        if (Result<void> s = query->prepare(kind); !s) return s.error();
    return query;
}

namespace {

Result<void> prepare_modules(Context& context, ComputePipeline& pipeline, const QueryKind& kind,
                             std::initializer_list<bool> point_texels) {
    if (!known(kind))
        return Error{"QueryKind: unknown reconstruction mode or gradient format", ErrorKind::invalid_argument};
    for (bool texel : point_texels)
        for (bool one : {false, true})
            if (Result<void> s = ensure_variant(context, pipeline, query_module(texel, one), kind_variant(kind)); !s)
                return Error{"cannot create the query pipeline: " + s.message(), s.error().kind, s.error().vk_result};
    return success();
}

}  // namespace

Result<void> Query::prepare(const QueryKind& kind) {
    return prepare_modules(*impl_->context, impl_->pipeline, kind, {false, true});
}

bool Query::prepared(const QueryKind& kind) const {
    if (!known(kind)) return false;
    for (bool texel : {false, true})
        for (bool one : {false, true})
            if (!impl_->pipeline.pipeline(query_module(texel, one), kind_variant(kind))) return false;
    return true;
}

std::uint32_t Query::live_bindings() const { return std::uint32_t(impl_->live.size()); }

Result<QueryBinding> Query::bind(const GpuAdf& adf, const QueryBuffers& buffers, std::uint32_t max_instances) {
    Context& context = *impl_->context;
    if (!adf.nodes.view || !adf.buckets.view || !adf.corners.view || adf.adfs.empty())
        return Error{"cannot bind an ADF that is not uploaded", ErrorKind::invalid_argument};
    if (!buffers.points || !buffers.results)
        return Error{"a query binding needs a points buffer and a results buffer", ErrorKind::invalid_argument};
    const VkDeviceSize range = context.properties().limits.maxStorageBufferRange;
    const VkDeviceSize texels = context.properties().limits.maxTexelBufferElements;
    for (auto [bytes, name] :
         {std::pair{buffers.points_bytes, "points"}, std::pair{buffers.results_bytes, "results"}}) {
        if (bytes < kQueryPointBytes)
            return Error{std::string("the ") + name + " buffer must hold at least one point (16 bytes), not " +
                             std::to_string(bytes) + " bytes (QueryBuffers::" + name + "_bytes)",
                         ErrorKind::invalid_argument};
        if (bytes > range)
            return Error{std::string("the ") + name + " buffer is " + format_bytes(bytes) +
                             ", more than this device's storage-buffer range (" + format_bytes(range) +
                             "): query in batches of at most " + std::to_string(range / kQueryPointBytes) + " points",
                         ErrorKind::limit};
    }
    if (buffers.points_texel_view && buffers.points_bytes / kQueryPointBytes > texels)
        return Error{"the points buffer holds " + std::to_string(buffers.points_bytes / kQueryPointBytes) +
                         " points, more than this device's texel-buffer elements (" + std::to_string(texels) +
                         "): query in batches of at most that many points, or without QueryBuffers::points_texel_view",
                     ErrorKind::limit};
    if (Result<void> s = check_max_instances(context, max_instances, "a query binding"); !s) return s.error();
    if (impl_->live.size() >= impl_->max_bindings)
        return Error{"all " + std::to_string(impl_->max_bindings) +
                         " query bindings of this query are in use: unbind the ones no longer needed, or create the "
                         "query with a larger QueryCreateInfo::max_bindings",
                     ErrorKind::limit};
    const QueryKind kind = query_kind(adf);
    if (Result<void> s = prepare_modules(context, impl_->pipeline, kind, {buffers.points_texel_view}); !s)
        return s.error();

    QueryBinding binding;
    binding.max_instances = max_instances;
    binding.max_points = std::min(buffers.points_bytes / kQueryPointBytes, buffers.results_bytes / kQueryResultBytes);
    auto free_buffers = [&] {
        Impl::Live made{VK_NULL_HANDLE, binding.instances, binding.bvh, binding.point_texels};
        impl_->destroy(made);
    };
    // The instance records and BVH, as the tracer's binding holds them (record() writes them).
    if (Result<void> s = create_instance_buffers(context, max_instances, binding.instances, binding.bvh, "query"); !s)
        return s.error();
    if (buffers.points_texel_view) {
        VkBufferViewCreateInfo info{};
        info.sType = VK_STRUCTURE_TYPE_BUFFER_VIEW_CREATE_INFO;
        info.buffer = buffers.points;
        info.format = kPointTexelFormat;
        info.range = buffers.points_bytes / kQueryPointBytes * kQueryPointBytes;
        if (Result<void> s =
                vk_check(vkCreateBufferView(context.device(), &info, context.allocator(), &binding.point_texels),
                         "vkCreateBufferView (query points)");
            !s) {
            free_buffers();
            return s.error();
        }
    }
    VkDescriptorSetAllocateInfo alloc{};
    alloc.sType = VK_STRUCTURE_TYPE_DESCRIPTOR_SET_ALLOCATE_INFO;
    alloc.descriptorPool = impl_->pool;
    alloc.descriptorSetCount = 1;
    alloc.pSetLayouts = &impl_->pipeline.set_layout;
    if (Result<void> s = vk_check(vkAllocateDescriptorSets(context.device(), &alloc, &binding.set),
                                  "vkAllocateDescriptorSets (query binding)");
        !s) {
        free_buffers();
        return s.error();
    }
    const std::pair<std::uint32_t, VkBufferView> views[kQueryTexelBuffers] = {
        {L::BINDING_NODES, adf.nodes.view},
        {L::BINDING_BUCKETS, adf.buckets.view},
        {L::BINDING_CORNERS, adf.corners.view},
        {L::BINDING_INSTANCES, binding.instances.view},
        {L::BINDING_BVH, binding.bvh.view}};
    const VkDescriptorBufferInfo storage[kQueryStorageBuffers] = {{buffers.points, 0, buffers.points_bytes},
                                                                  {buffers.results, 0, buffers.results_bytes}};
    const std::uint32_t storage_bindings[kQueryStorageBuffers] = {L::BINDING_QUERY_POINTS, L::BINDING_QUERY_RESULTS};

    const VkDescriptorImageInfo corner_image{VK_NULL_HANDLE, adf.corner_image.view,
                                             VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL};
    VkWriteDescriptorSet writes[kQueryTexelBuffers + kQueryStorageBuffers + 1] = {};
    writes[kQueryTexelBuffers + kQueryStorageBuffers].descriptorType = kCornerImage;
    writes[kQueryTexelBuffers + kQueryStorageBuffers].dstBinding = L::BINDING_CORNER_IMAGE;
    writes[kQueryTexelBuffers + kQueryStorageBuffers].pImageInfo = &corner_image;
    for (std::uint32_t i = 0; i < kQueryTexelBuffers; ++i) {
        writes[i].descriptorType = kTexel;
        writes[i].dstBinding = views[i].first;
        writes[i].pTexelBufferView = &views[i].second;
    }
    for (std::uint32_t i = 0; i < kQueryStorageBuffers; ++i) {
        VkWriteDescriptorSet& w = writes[kQueryTexelBuffers + i];
        if (i == 0 && buffers.points_texel_view) {
            w.descriptorType = kTexel;
            w.dstBinding = L::BINDING_QUERY_POINT_TEXELS;
            w.pTexelBufferView = &binding.point_texels;
        } else {
            w.descriptorType = kStorage;
            w.dstBinding = storage_bindings[i];
            w.pBufferInfo = &storage[i];
        }
    }
    for (VkWriteDescriptorSet& w : writes) {
        w.sType = VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET;
        w.dstSet = binding.set;
        w.descriptorCount = 1;
    }
    vkUpdateDescriptorSets(context.device(), std::uint32_t(std::size(writes)), writes, 0, nullptr);
    binding.kind = kind;
    binding.upload_id = adf.upload_id;
    impl_->live.push_back({binding.set, binding.instances, binding.bvh, binding.point_texels});
    return binding;
}

void Query::unbind(QueryBinding& binding) {
    auto& live = impl_->live;
    const auto it = std::find_if(live.begin(), live.end(), [&](const Impl::Live& b) { return b.set == binding.set; });
    if (binding.set && it != live.end()) {
        vkFreeDescriptorSets(impl_->context->device(), impl_->pool, 1, &binding.set);
        impl_->destroy(*it);
        live.erase(it);
    }
    binding.set = VK_NULL_HANDLE;
    binding.instances = binding.bvh = GpuBuffer{};
    binding.point_texels = VK_NULL_HANDLE;
}

Result<void> Query::record(VkCommandBuffer cmd, const QueryBinding& binding, const GpuAdf& adf,
                           std::span<const TraceInstance> instances, std::uint64_t count) const {
    if (!binding.set) return Error{"the query binding is empty", ErrorKind::invalid_argument};
    if (binding.kind != query_kind(adf) || binding.upload_id != adf.upload_id)
        return Error{"the query binding was made for another ADF (bind again after every upload)",
                     ErrorKind::invalid_argument};
    if (count > binding.max_points)
        return Error{std::to_string(count) + " points, but the query binding's buffers hold " +
                         std::to_string(binding.max_points) + " (QueryBuffers: 16 bytes a point)",
                     ErrorKind::limit};
    if (instances.size() > binding.max_instances)
        return Error{std::to_string(instances.size()) + " instances, but the query binding was made for at most " +
                         std::to_string(binding.max_instances) + " (Query::bind's max_instances)",
                     ErrorKind::limit};
    const bool point_texels = binding.point_texels != VK_NULL_HANDLE;
    if (!impl_->pipeline.pipeline(query_module(point_texels, false), kind_variant(binding.kind)))
        return Error{"the query binding was made by another query (bind the ADF with this one)",
                     ErrorKind::invalid_argument};
    // The records' camera texels are the tracer's alone; the query reads the others.
    auto frame = plan_instances(adf, TraceCamera{}, instances);
    if (!frame) return frame.error();
    if (count == 0) return success();
    const std::uint32_t bvh_instances = std::uint32_t(frame->bvh.size() / L::BVH_NODE_TEXELS + 1) / 2;
    const VkPipeline pipeline =
        impl_->pipeline.pipeline(query_module(point_texels, bvh_instances == 1), kind_variant(binding.kind));

    vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_PIPELINE_STAGE_TRANSFER_BIT, 0, 0, nullptr, 0,
                         nullptr, 0, nullptr);
    constexpr std::size_t kUpdateLimit = 65536;  // vkCmdUpdateBuffer's most bytes per call
    auto update = [&](VkBuffer buffer, const std::vector<glm::uvec4>& data) {
        const std::size_t bytes = data.size() * sizeof(glm::uvec4);
        for (std::size_t offset = 0; offset < bytes; offset += kUpdateLimit)
            vkCmdUpdateBuffer(cmd, buffer, offset, std::min(kUpdateLimit, bytes - offset),
                              reinterpret_cast<const std::uint8_t*>(data.data()) + offset);
    };
    update(binding.instances.buffer, frame->records);
    update(binding.bvh.buffer, frame->bvh);
    for (VkBuffer buffer : {binding.instances.buffer, binding.bvh.buffer})
        buffer_barrier(cmd, buffer, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_WRITE_BIT,
                       VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_ACCESS_SHADER_READ_BIT);

    L::QueryParams params{};
    params.count = glm::uvec4(std::uint32_t(count), 0u, bvh_instances, 0u);
    vkCmdBindPipeline(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, pipeline);
    vkCmdBindDescriptorSets(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, impl_->pipeline.layout, 0, 1, &binding.set, 0,
                            nullptr);
    const std::uint64_t groups = (count + L::QUERY_WORKGROUP - 1) / L::QUERY_WORKGROUP;
    const std::uint64_t max_groups = impl_->context->properties().limits.maxComputeWorkGroupCount[0];
    for (std::uint64_t first = 0; first < groups; first += max_groups) {
        if (first > 0) {
            // Disjoint points of the same buffer; the barrier keeps that well-defined for the
            // synchronisation rules, which see the descriptor's whole range.
            VkMemoryBarrier barrier{VK_STRUCTURE_TYPE_MEMORY_BARRIER, nullptr, VK_ACCESS_SHADER_WRITE_BIT,
                                    VK_ACCESS_SHADER_WRITE_BIT};
            vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, 0, 1,
                                 &barrier, 0, nullptr, 0, nullptr);
        }
        params.count.y = std::uint32_t(first * L::QUERY_WORKGROUP);
        vkCmdPushConstants(cmd, impl_->pipeline.layout, VK_SHADER_STAGE_COMPUTE_BIT, 0, sizeof(params), &params);
        vkCmdDispatch(cmd, std::uint32_t(std::min(max_groups, groups - first)), 1, 1);
    }
    return success();
}

namespace {

// The points' indices in Morton order over their box (10 bits an axis; points with a coordinate
// that is not finite first): neighbours in space become neighbours in a SIMD group, so that the
// group's lanes walk the same instances. That took a third to a half off scene queries of
// points spread over the scene's box (docs/performance-log.md); a single instance has no walk
// to share and gains nothing.
std::vector<std::uint32_t> morton_order(std::span<const glm::vec3> points) {
    glm::vec3 lo(HUGE_VALF), hi(-HUGE_VALF);
    auto finite = [](glm::vec3 p) { return std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z); };
    for (glm::vec3 p : points)
        if (finite(p)) lo = glm::min(lo, p), hi = glm::max(hi, p);
    const glm::vec3 scale = 1023.0f / glm::max(hi - lo, glm::vec3(1e-30f));
    std::vector<std::uint64_t> keyed(points.size());
    for (std::size_t i = 0; i < points.size(); ++i) {
        std::uint32_t code = 0;
        if (finite(points[i])) {
            const glm::uvec3 q = glm::uvec3(glm::clamp((points[i] - lo) * scale, glm::vec3(0.0f), glm::vec3(1023.0f)));
            code =
                1u + std::uint32_t(glm::bitfieldInterleave(std::uint16_t(q.x), std::uint16_t(q.y), std::uint16_t(q.z)));
        }
        keyed[i] = (std::uint64_t(code) << 32) | i;
    }
    std::sort(keyed.begin(), keyed.end());
    std::vector<std::uint32_t> order(points.size());
    for (std::size_t i = 0; i < points.size(); ++i) order[i] = std::uint32_t(keyed[i]);
    return order;
}

}  // namespace

Result<std::vector<glm::vec4>> query_points(Context& context, Query& query, const GpuAdf& adf,
                                            std::span<const TraceInstance> instances,
                                            std::span<const glm::vec3> points) {
    std::vector<glm::vec4> results(points.size());
    if (points.empty()) return results;
    // Each point's result is its own, so the order changes nothing but the time.
    const std::vector<std::uint32_t> order =
        instances.size() > 1 && points.size() <= UINT32_MAX ? morton_order(points) : std::vector<std::uint32_t>{};
    const VkPhysicalDeviceLimits& limits = context.properties().limits;
    const std::uint64_t batch = std::min<std::uint64_t>(
        {points.size(), limits.maxStorageBufferRange / kQueryPointBytes, limits.maxTexelBufferElements});
    const std::uint32_t max_instances = std::uint32_t(std::max<std::size_t>(1, instances.size()));
    HostBuffer input, output;
    QueryBinding binding;
    auto cleanup = [&] {
        query.unbind(binding);
        destroy_host_buffer(context, input);
        destroy_host_buffer(context, output);
    };
    auto fail = [&](const Error& e) -> Result<std::vector<glm::vec4>> {
        cleanup();
        return e;
    };
    // The points through a texel view: lavapipe reads them with less work so (query.h).
    auto in = create_host_buffer(context, batch * kQueryPointBytes,
                                 VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | VK_BUFFER_USAGE_UNIFORM_TEXEL_BUFFER_BIT,
                                 "query points");
    if (!in) return fail(in.error());
    input = in.value();
    auto out =
        create_host_buffer(context, batch * kQueryResultBytes, VK_BUFFER_USAGE_STORAGE_BUFFER_BIT, "query results");
    if (!out) return fail(out.error());
    output = out.value();
    auto bound = query.bind(
        adf, {input.buffer.buffer, input.buffer.size, output.buffer.buffer, output.buffer.size, true}, max_instances);
    if (!bound) return fail(bound.error());
    binding = bound.value();
    for (std::size_t first = 0; first < points.size(); first += batch) {
        const std::size_t n = std::min<std::size_t>(batch, points.size() - first);
        auto* dst = static_cast<glm::vec4*>(input.mapped);
        for (std::size_t i = 0; i < n; ++i)
            dst[i] = glm::vec4(points[order.empty() ? first + i : order[first + i]], 1.0f);
        Result<void> recorded = success();
        Result<void> run = submit_and_wait(context, [&](VkCommandBuffer cmd) {
            recorded = query.record(cmd, binding, adf, instances, n);
            buffer_barrier(cmd, output.buffer.buffer, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_ACCESS_SHADER_WRITE_BIT,
                           VK_PIPELINE_STAGE_HOST_BIT, VK_ACCESS_HOST_READ_BIT);
        });
        if (!recorded) return fail(recorded.error());
        if (!run) return fail(run.error());
        const auto* got = static_cast<const glm::vec4*>(output.mapped);
        if (order.empty())
            std::memcpy(results.data() + first, got, n * kQueryResultBytes);
        else
            for (std::size_t i = 0; i < n; ++i) results[order[first + i]] = got[i];
    }
    cleanup();
    return results;
}

}  // namespace vkadf
