// Hostile and broken input: hundreds of damaged .adf files and broken glTF files, grouped in
// classes. Every case must be refused with an Error (or, where noted, load into something that
// keeps every promise); never a crash, never an allocation much larger than the input. Each
// class prints "hostile: CLASS cases N refused M" for docs/robustness.md.
#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <memory>
#include <limits>
#include <new>
#include <random>
#include <string>
#include <vector>

#include <malloc.h>
#include <zlib.h>

#include <gtest/gtest.h>

#include "support.h"
#include "vkadf/adf.h"
#include "vkadf/build.h"
#include "vkadf/distance.h"
#include "vkadf/camera.h"
#include "vkadf/gpu.h"
#include "vkadf/mesh.h"
#include "vkadf/offscreen.h"
#include "vkadf/tracer.h"
#include "shaders/layout.h"

// ---- Allocation tracking -------------------------------------------------------------------
// g_largest: the largest single allocation while g_track is on (a hostile count must not reach
// new). g_cap: when not 0, an allocation that would take the live heap past it throws
// bad_alloc, so a runaway allocation fails one test instead of exhausting the machine.
namespace {
std::atomic<bool> g_track{false};
std::atomic<std::size_t> g_largest{0};
std::atomic<std::size_t> g_live{0};
std::atomic<std::size_t> g_cap{0};
void* tracked_alloc(std::size_t n) {
    if (g_track.load(std::memory_order_relaxed)) {
        std::size_t seen = g_largest.load();
        while (n > seen && !g_largest.compare_exchange_weak(seen, n)) {}
    }
    void* p = std::malloc(n ? n : 1);
    if (!p) throw std::bad_alloc();
    const std::size_t size = malloc_usable_size(p);
    const std::size_t live = g_live.fetch_add(size) + size, cap = g_cap.load(std::memory_order_relaxed);
    if (cap && live > cap) {
        g_live -= size;
        std::free(p);
        throw std::bad_alloc();
    }
    return p;
}
void tracked_free(void* p) {
    if (!p) return;
    g_live -= malloc_usable_size(p);
    std::free(p);
}
}  // namespace
void* operator new(std::size_t n) { return tracked_alloc(n); }
void* operator new[](std::size_t n) { return tracked_alloc(n); }
void operator delete(void* p) noexcept { tracked_free(p); }
void operator delete[](void* p) noexcept { tracked_free(p); }
void operator delete(void* p, std::size_t) noexcept { tracked_free(p); }
void operator delete[](void* p, std::size_t) noexcept { tracked_free(p); }

namespace vkadf {
namespace {

using Bytes = std::vector<std::uint8_t>;
constexpr std::size_t kHeader = 128;
const std::uint32_t kLeafSurface = layout::file_node(layout::FILE_NODE_SURFACE, 0u),
                    kInternal = layout::file_node(layout::FILE_NODE_INTERNAL, 0u),
                    kTypeMask = ~layout::FILE_NODE_PAYLOAD_MASK;
constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
constexpr float kInf = std::numeric_limits<float>::infinity();

// ---- A real ADF: the bunny at max level 5, built once -----------------------------------------
const Adf& bunny_adf() {
    static const Adf adf = [] {
        auto mesh = load_gltf(test::sample_mesh());
        if (!mesh) ADD_FAILURE() << mesh.message();
        auto oracle = DistanceOracle::create(*mesh);
        if (!oracle) ADD_FAILURE() << oracle.message();
        BuildParams params;
        params.max_level = 5;
        auto built = build_adf(**oracle, params);
        if (!built) ADD_FAILURE() << built.message();
        return built ? *built : Adf{};
    }();
    return adf;
}

void put_u32(Bytes& b, std::size_t at, std::uint32_t v) {
    for (int i = 0; i < 4; ++i) b[at + i] = std::uint8_t(v >> (8 * i));
}
void put_u64(Bytes& b, std::size_t at, std::uint64_t v) {
    for (int i = 0; i < 8; ++i) b[at + i] = std::uint8_t(v >> (8 * i));
}
void put_f64(Bytes& b, std::size_t at, double v) {
    std::uint64_t bits;
    std::memcpy(&bits, &v, 8);
    put_u64(b, at, bits);
}
void put_f32(Bytes& b, std::size_t at, float v) {
    std::uint32_t bits;
    std::memcpy(&bits, &v, 4);
    put_u32(b, at, bits);
}
// Re-seals a modified file so that only the checks after the CRC can catch the change.
void fix_crc(Bytes& b) { put_u32(b, b.size() - 4, std::uint32_t(crc32(0L, b.data(), uInt(b.size() - 4)))); }

// Depth of every node (root 0), from the breadth-first child links of a valid ADF.
std::vector<int> node_depths(const Adf& adf) {
    std::vector<int> depth(adf.nodes.size(), 0);
    for (std::size_t i = 0; i < adf.nodes.size(); ++i)
        if ((adf.nodes[i] & kTypeMask) == kInternal)
            for (std::uint32_t c = 0; c < 8; ++c) depth[adf.nodes[i] + c] = depth[i] + 1;
    return depth;
}
std::vector<std::size_t> internal_nodes(const Adf& adf) {
    std::vector<std::size_t> out;
    for (std::size_t i = 0; i < adf.nodes.size(); ++i)
        if ((adf.nodes[i] & kTypeMask) == kInternal) out.push_back(i);
    return out;
}
std::vector<std::size_t> leaf_nodes(const Adf& adf) {
    std::vector<std::size_t> out;
    for (std::size_t i = 0; i < adf.nodes.size(); ++i)
        if ((adf.nodes[i] & kTypeMask) != kInternal) out.push_back(i);
    return out;
}

// Points spread over (and a little beyond) the root cube, for sample() on whatever loaded.
std::vector<glm::vec3> probe_points(const Adf& adf) {
    std::vector<glm::vec3> points;
    std::mt19937 rng(7);
    std::uniform_real_distribution<float> u(-0.1f, 1.1f);
    for (int i = 0; i < 64; ++i)
        points.push_back(glm::vec3(adf.root_min) + float(adf.root_size) * glm::vec3(u(rng), u(rng), u(rng)));
    return points;
}

// One class of damaged files: counts the cases and the refusals, and checks that every
// refusal has a message and that nothing allocated more than a small multiple of the input.
struct Tally {
    std::string name;
    std::size_t cases = 0, refused = 0, loaded_valid = 0;
    std::size_t largest_allocation = 0;

    // Returns the parse result for callers that accept a valid load.
    Result<Adf> parse(const Bytes& bytes) {
        ++cases;
        g_largest = 0;
        g_track = true;
        Result<Adf> adf = parse_adf(bytes.data(), bytes.size());
        g_track = false;
        largest_allocation = std::max(largest_allocation, g_largest.load());
        // The parsed arrays together are at most the file; one vector is at most that, plus
        // the validator's per-node depth bytes and message strings.
        EXPECT_LE(g_largest.load(), bytes.size() + 4096) << name << ": allocation larger than the file";
        if (!adf) {
            ++refused;
            EXPECT_FALSE(adf.message().empty()) << name;
        }
        return adf;
    }
    void expect_refused(const Bytes& bytes, const std::string& what) {
        auto adf = parse(bytes);
        EXPECT_FALSE(adf) << name << ": " << what << " was accepted";
    }
    void expect_refused(const Adf& adf, const std::string& what) {
        EXPECT_FALSE(validate(adf)) << name << ": validate() accepted " << what;
        expect_refused(serialize_adf(adf), what);
    }
    // Refused, or loaded into an ADF that validates and can be sampled everywhere.
    void expect_refused_or_valid(const Bytes& bytes) {
        auto adf = parse(bytes);
        if (!adf) return;
        ++loaded_valid;
        EXPECT_TRUE(validate(*adf)) << name;
        for (const glm::vec3& p : probe_points(*adf)) {
            int level = -1;
            (void)sample(*adf, p, nullptr, &level);
            EXPECT_GE(level, 0);
            EXPECT_LE(level, int(adf->max_level));
        }
    }
    ~Tally() {
        std::printf("hostile: %-34s cases %5zu  refused %5zu", name.c_str(), cases, refused);
        if (loaded_valid) std::printf("  loaded-and-valid %zu", loaded_valid);
        std::printf("  largest allocation %zu B\n", largest_allocation);
    }
};

class HostileAdf : public ::testing::Test {
protected:
    void SetUp() override {
        adf = bunny_adf();
        ASSERT_FALSE(adf.nodes.empty());
        ASSERT_TRUE(validate(adf));
        file = serialize_adf(adf);
        ASSERT_TRUE(parse_adf(file.data(), file.size()));
    }
    Adf adf;
    Bytes file;
};

TEST_F(HostileAdf, TheBaseIsARealMultiLevelOctree) {
    const std::vector<int> depth = node_depths(adf);
    EXPECT_EQ(*std::max_element(depth.begin(), depth.end()), 5);
    EXPECT_GT(internal_nodes(adf).size(), 8u);
    std::printf("hostile: base ADF bunny level 5: %zu nodes, %zu leaves, %zu corners, %zu bytes\n", adf.nodes.size(),
                adf.leaf_count(), adf.corner_count(), file.size());
}

TEST_F(HostileAdf, Truncation) {
    Tally t{"truncation"};
    // Every length inside the header and its neighbourhood, then lengths spread over the payload.
    for (std::size_t n = 0; n <= kHeader + 8; ++n) t.expect_refused(Bytes(file.begin(), file.begin() + n), "a prefix");
    for (std::size_t n = kHeader + 9; n < file.size(); n += std::max<std::size_t>(1, file.size() / 200))
        t.expect_refused(Bytes(file.begin(), file.begin() + n), "a prefix");
    t.expect_refused(Bytes(file.begin(), file.end() - 1), "all but the last byte");
    // Truncated and re-sealed: the CRC matches, the counts do not.
    for (std::size_t n = kHeader + 4; n < file.size(); n += file.size() / 50) {
        Bytes b(file.begin(), file.begin() + n);
        fix_crc(b);
        t.expect_refused(b, "a re-sealed prefix");
    }
    // Trailing bytes.
    for (std::size_t extra : {1, 3, 4, 32, 4096}) {
        Bytes b = file;
        b.insert(b.end() - 4, extra, 0);
        fix_crc(b);
        t.expect_refused(b, "trailing bytes");
    }
    EXPECT_EQ(t.refused, t.cases);
}

TEST_F(HostileAdf, BitFlipsWithoutResealing) {
    Tally t{"bit flips (CRC not fixed)"};
    std::mt19937 rng(1);
    for (int i = 0; i < 400; ++i) {
        Bytes b = file;
        const std::size_t at = rng() % b.size();
        b[at] ^= std::uint8_t(1u << (rng() % 8));
        t.expect_refused(b, "a flipped bit at " + std::to_string(at));
    }
    EXPECT_EQ(t.refused, t.cases);
}

// 600 copies of `file` (the serialized `adf`) with 1-3 bits flipped and the CRC re-sealed, half
// of them in the header and the node/leaf tables, where they matter most.
std::vector<Bytes> resealed_bit_flips(const Adf& adf, const Bytes& file) {
    std::vector<Bytes> out;
    std::mt19937 rng(2);
    for (int i = 0; i < 600; ++i) {
        Bytes b = file;
        const std::size_t structure = kHeader + 4 * (adf.nodes.size() + adf.leaf_corners.size());
        const std::size_t at = (i % 2 ? rng() % structure : rng() % (b.size() - 4));
        for (int k = 0; k < 1 + i % 3; ++k) b[(at + 7 * k) % (b.size() - 4)] ^= std::uint8_t(1u << (rng() % 8));
        fix_crc(b);
        out.push_back(std::move(b));
    }
    return out;
}

TEST_F(HostileAdf, BitFlipsResealed) {
    // With the CRC recomputed only the header checks and validate() stand between the flip and
    // the tracer: a flip in a corner value's low bits is a different but valid ADF (traced on
    // the GPU by ValidButHostileFilesUploadAndTraceWithinTheStepBudget).
    Tally t{"bit flips (CRC fixed)"};
    for (const Bytes& b : resealed_bit_flips(adf, file)) t.expect_refused_or_valid(b);
    EXPECT_GT(t.refused, 0u);
}

TEST_F(HostileAdf, WrongMagicAndVersion) {
    Tally t{"wrong magic / version / mode"};
    for (std::size_t at = 0; at < 8; ++at)
        for (std::uint8_t x : {0x01, 0x20, 0x80}) {
            Bytes b = file;
            b[at] ^= x;
            fix_crc(b);
            t.expect_refused(b, "bad magic");
        }
    for (std::uint32_t version : {0u, 3u, 7u, 0x01000000u, 0xFFFFFFFFu}) {
        Bytes b = file;
        put_u32(b, 8, version);
        fix_crc(b);
        t.expect_refused(b, "version " + std::to_string(version));
    }
    // 0, 2: known modes whose values per corner disagree with the file's 4; the rest unknown.
    for (std::uint32_t mode : {0u, 2u, kModeCount, kModeCount + 1, 0x80000000u, 0xFFFFFFFFu}) {
        Bytes b = file;
        put_u32(b, 12, mode);
        fix_crc(b);
        t.expect_refused(b, "mode " + std::to_string(mode));
    }
    for (std::uint32_t per : {0u, 1u, 8u, 0xFFFFFFFFu}) {
        Bytes b = file;
        put_u32(b, 112, per);
        fix_crc(b);
        t.expect_refused(b, "values per corner " + std::to_string(per));
    }
    for (std::uint32_t gradients : {2u, 0xFFFFFFFFu}) {
        Bytes b = file;
        put_u32(b, 116, gradients);
        fix_crc(b);
        t.expect_refused(b, "gradient format " + std::to_string(gradients));
    }
    for (std::size_t at = 120; at < kHeader; at += 4) {  // reserved
        Bytes b = file;
        put_u32(b, at, 1);
        fix_crc(b);
        t.expect_refused(b, "reserved bytes");
    }
    for (std::uint32_t surface : {2u, 0xFFFFFFFFu}) {
        Bytes b = file;
        put_u32(b, 20, surface);
        fix_crc(b);
        t.expect_refused(b, "surface flag");
    }
    EXPECT_EQ(t.refused, t.cases);
}

TEST_F(HostileAdf, CountsThatDoNotAddUp) {
    Tally t{"node/leaf/corner counts off"};
    const std::uint64_t counts[3] = {adf.nodes.size(), adf.leaf_count(), adf.corner_count()};
    for (int field = 0; field < 3; ++field)
        for (std::int64_t delta : {-8, -2, -1, 1, 2, 8}) {
            Bytes b = file;
            put_u64(b, 88 + 8 * field, std::uint64_t(std::int64_t(counts[field]) + delta));
            fix_crc(b);
            t.expect_refused(b, "count " + std::to_string(field) + " off by " + std::to_string(delta));
        }
    // Counts that move bytes between sections yet keep the total: 8 nodes more, one leaf less.
    {
        Bytes b = file;
        put_u64(b, 88, counts[0] + 8);
        put_u64(b, 96, counts[1] - 1);
        fix_crc(b);
        t.expect_refused(b, "bytes moved from leaves to nodes");
    }
    // Zero of everything in a header-only file.
    {
        Bytes b(file.begin(), file.begin() + kHeader + 4);
        put_u64(b, 88, 0);
        put_u64(b, 96, 0);
        put_u64(b, 104, 0);
        fix_crc(b);
        t.expect_refused(b, "an empty octree");
    }
    EXPECT_EQ(t.refused, t.cases);
}

TEST_F(HostileAdf, SizesMeantToExhaustMemory) {
    Tally t{"counts meant to exhaust memory"};
    const std::uint64_t payload = file.size() - kHeader - 4;
    const std::uint64_t huge[] = {std::uint64_t(1) << 32,
                                  std::uint64_t(1) << 40,
                                  std::uint64_t(1) << 62,
                                  (std::uint64_t(1) << 62) + payload / 4,   // 4 * n wraps to the payload
                                  (std::uint64_t(1) << 59) + payload / 32,  // 32 * n wraps
                                  std::numeric_limits<std::uint64_t>::max(),
                                  std::numeric_limits<std::uint64_t>::max() / 4 + 1};
    for (int field = 0; field < 3; ++field)
        for (std::uint64_t n : huge) {
            Bytes b = file;
            put_u64(b, 88 + 8 * field, n);
            fix_crc(b);
            t.expect_refused(b, "count " + std::to_string(n));
        }
    // All three at once, and a tiny file that claims a huge octree.
    for (std::uint64_t n : huge) {
        Bytes b(file.begin(), file.begin() + kHeader + 4);
        for (int field = 0; field < 3; ++field) put_u64(b, 88 + 8 * field, n);
        fix_crc(b);
        t.expect_refused(b, "a header-only file with huge counts");
    }
    EXPECT_EQ(t.refused, t.cases);
    EXPECT_LE(t.largest_allocation, file.size() + 4096);
}

TEST_F(HostileAdf, ChildIndicesOutOfRange) {
    Tally t{"child index out of range"};
    const std::uint32_t count = std::uint32_t(adf.nodes.size());
    for (std::size_t i : internal_nodes(adf))
        for (std::uint32_t child : {count - 7, count, count + 1, layout::FILE_NODE_PAYLOAD_MASK}) {
            if (t.cases >= 200) break;
            Adf bad = adf;
            bad.nodes[i] = kInternal | child;
            t.expect_refused(bad, "node " + std::to_string(i) + " -> " + std::to_string(child));
        }
    EXPECT_EQ(t.refused, t.cases);
}

TEST_F(HostileAdf, Cycles) {
    Tally t{"cycle (child -> self/ancestor)"};
    const std::vector<std::size_t> internals = internal_nodes(adf);
    for (std::size_t i : internals) {
        if (t.cases >= 200) break;
        // To the root, to itself, and to the block holding its own parent.
        for (std::uint32_t target : {0u, std::uint32_t(i), std::uint32_t(i > 8 ? i - 8 : 1)}) {
            if (target == adf.nodes[i]) continue;  // the root's own children: not a change
            Adf bad = adf;
            bad.nodes[i] = kInternal | target;
            t.expect_refused(bad, "node " + std::to_string(i) + " -> " + std::to_string(target));
        }
    }
    // A leaf turned into an internal node whose children include an ancestor of it.
    for (std::size_t leaf : leaf_nodes(adf)) {
        if (t.cases >= 300) break;
        Adf bad = adf;
        bad.nodes[leaf] = kInternal | 1u;
        t.expect_refused(bad, "leaf " + std::to_string(leaf) + " -> 1");
    }
    EXPECT_EQ(t.refused, t.cases);
}

TEST_F(HostileAdf, NodeWithTwoParents) {
    Tally t{"node with two parents"};
    const std::vector<std::size_t> internals = internal_nodes(adf);
    // An internal node pointing at the child block of a later internal node, or a leaf turned
    // into an internal node sharing a later node's children: children after the parent, in
    // range, but claimed twice.
    for (std::size_t a = 0; a + 1 < internals.size() && t.cases < 300; ++a) {
        const std::size_t b = internals[a + 1];
        Adf bad = adf;
        bad.nodes[internals[a]] = adf.nodes[b];
        t.expect_refused(bad, "node " + std::to_string(internals[a]) + " shares children");
    }
    for (std::size_t leaf : leaf_nodes(adf)) {
        if (t.cases >= 400) break;
        for (std::size_t b : internals)
            if (adf.nodes[b] > leaf) {
                Adf bad = adf;
                bad.nodes[leaf] = adf.nodes[b];
                t.expect_refused(bad, "leaf " + std::to_string(leaf) + " shares children");
                break;
            }
    }
    // Overlapping child blocks (shifted by one).
    for (std::size_t i : internals) {
        if (i == 0) continue;
        Adf bad = adf;
        bad.nodes[i] = adf.nodes[i] + 1;
        t.expect_refused(bad, "shifted child block");
        if (t.cases >= 450) break;
    }
    EXPECT_EQ(t.refused, t.cases);
}

TEST_F(HostileAdf, LeafIndexOutOfRange) {
    Tally t{"leaf index out of range"};
    const std::uint32_t leaves = std::uint32_t(adf.leaf_count());
    for (std::size_t i : leaf_nodes(adf)) {
        if (t.cases >= 200) break;
        for (std::uint32_t payload : {leaves, leaves + 1, layout::FILE_NODE_PAYLOAD_MASK}) {
            Adf bad = adf;
            bad.nodes[i] = (adf.nodes[i] & kTypeMask) | payload;
            t.expect_refused(bad, "leaf payload " + std::to_string(payload));
        }
    }
    // Unknown node type 3.
    for (std::size_t i = 0; i < adf.nodes.size() && i < 50; ++i) {
        Adf bad = adf;
        bad.nodes[i] = layout::file_node(3u, layout::file_node_payload(adf.nodes[i]));  // no such type
        t.expect_refused(bad, "node type 3");
    }
    EXPECT_EQ(t.refused, t.cases);
}

TEST_F(HostileAdf, CornerIndexOutOfRange) {
    Tally t{"corner index out of range"};
    const std::uint32_t corners = std::uint32_t(adf.corner_count());
    std::mt19937 rng(3);
    for (int i = 0; i < 200; ++i) {
        Adf bad = adf;
        const std::uint32_t values[] = {corners, corners + 1, 0x7FFFFFFFu, 0xFFFFFFFFu};
        bad.leaf_corners[rng() % bad.leaf_corners.size()] = values[i % 4];
        t.expect_refused(bad, "corner index");
    }
    // Leaf table not a multiple of 8, and corner values not a multiple of 4 (in memory only:
    // the file format cannot express either).
    Adf odd = adf;
    odd.leaf_corners.pop_back();
    EXPECT_FALSE(validate(odd));
    odd = adf;
    odd.corner_values.pop_back();
    EXPECT_FALSE(validate(odd));
    EXPECT_EQ(t.refused, t.cases);
}

TEST_F(HostileAdf, NonFiniteValues) {
    Tally t{"NaN / inf / out-of-fp16 values"};
    std::mt19937 rng(4);
    const float values[] = {kNaN, kInf, -kInf, 65520.0f, -1e30f, std::numeric_limits<float>::signaling_NaN()};
    for (int i = 0; i < 120; ++i) {
        Adf bad = adf;
        bad.corner_values[rng() % bad.corner_values.size()] = values[i % 6];
        t.expect_refused(bad, "corner value");
    }
    // Header doubles and floats.
    const double doubles[] = {std::nan(""), HUGE_VAL, -HUGE_VAL};
    for (std::size_t at : {24u, 32u, 40u, 48u, 56u})  // max_error, root_min xyz, root_size
        for (double v : doubles) {
            Bytes b = file;
            put_f64(b, at, v);
            fix_crc(b);
            t.expect_refused(b, "header double at " + std::to_string(at));
        }
    for (double v : {0.0, -1.0, -0.0}) {  // root side must be positive; max error too
        Bytes b = file;
        put_f64(b, 56, v);
        fix_crc(b);
        t.expect_refused(b, "root size " + std::to_string(v));
        b = file;
        put_f64(b, 24, v);
        fix_crc(b);
        t.expect_refused(b, "max error " + std::to_string(v));
    }
    for (std::size_t at = 64; at < 88; at += 4)  // bbox
        for (float v : {kNaN, kInf}) {
            Bytes b = file;
            put_f32(b, at, v);
            fix_crc(b);
            t.expect_refused(b, "bbox float at " + std::to_string(at));
        }
    EXPECT_EQ(t.refused, t.cases);
}

// Found by fuzz_adf (tests/fuzz_corpus/regressions/adf-root-size-underflows-float): a root side of
// 7.6e-155 is a finite positive double, so validate() accepted it, but sample() works in float,
// where it is 0: local coordinates become NaN and the float -> uint conversion in find_leaf()
// is undefined behaviour (UBSan report). The same for sides or corners beyond float range. The
// root cube must be representable in float (the GPU's precision) to be accepted.
TEST_F(HostileAdf, RootCubeOutsideFloatRange) {
    Tally t{"root cube outside float range"};
    for (double size : {7.607507545824211e-155, 1e-50, 1e39, 1e300}) {
        Bytes b = file;
        put_f64(b, 56, size);
        fix_crc(b);
        t.expect_refused(b, "root size " + std::to_string(size));
    }
    for (double corner : {1e39, -1e300}) {
        Bytes b = file;
        put_f64(b, 32, corner);
        fix_crc(b);
        t.expect_refused(b, "root min " + std::to_string(corner));
    }
    EXPECT_EQ(t.refused, t.cases);
}

TEST_F(HostileAdf, DepthBeyondMaxLevel) {
    Tally t{"depth beyond max level"};
    for (std::uint32_t level = 1; level < 5; ++level) {  // the octree is 5 deep
        Adf bad = adf;
        bad.max_level = level;
        t.expect_refused(bad, "max level " + std::to_string(level));
    }
    for (std::uint32_t level : {0u, 13u, 255u, 0xFFFFFFFFu}) {
        Bytes b = file;
        put_u32(b, 16, level);
        fix_crc(b);
        t.expect_refused(b, "max level " + std::to_string(level));
    }
    // A chain 13 levels deep (deeper than the format allows) with max level 12.
    Adf deep;
    deep.mode = Mode::trilinear;
    deep.max_level = 12;
    deep.max_error = 1e-3;
    // Node 0 internal -> 1..8; node 1 internal -> 9..16; ... each block's first node splits.
    deep.nodes.push_back(kInternal | 1u);
    for (int level = 1; level <= 13; ++level) {
        const std::size_t block = deep.nodes.size();
        for (int c = 0; c < 8; ++c) deep.nodes.push_back(kLeafSurface | 0u);
        if (level < 13) deep.nodes[block] = kInternal | std::uint32_t(block + 8);
    }
    for (std::uint32_t c = 0; c < 8; ++c) deep.leaf_corners.push_back(c);
    deep.corner_values.assign(8, 0.5f);
    t.expect_refused(deep, "a 13-level chain");
    deep.nodes.resize(1 + 12 * 8);  // the same chain cut at 12 levels is fine
    deep.nodes[1 + 11 * 8] = kLeafSurface | 0u;
    EXPECT_TRUE(validate(deep)) << validate(deep).message();
    EXPECT_EQ(t.refused, t.cases);
}

// upload_adf validates first: an invalid ADF gets an Error and creates nothing on the device.
// Validation messages go to a vector that outlives the context: the context destroys its
// device while its messenger still listens, so a Vulkan object left behind by a refused upload
// would be reported then ("... has not been destroyed"). The control below shows that a
// deliberately leaked upload is indeed reported that way.
std::vector<std::string> run_with_context(const std::function<void(Context&)>& body) {
    auto messages = std::make_shared<std::vector<std::string>>();
    ContextCreateInfo info;
    info.validation = true;
    info.on_validation_message = [messages](const std::string& m) { messages->push_back(m); };
    auto context = Context::create(info);
    if (!context) {
        ADD_FAILURE() << "cannot create a validated Vulkan context: " << context.message();
        return {"no context"};
    }
    body(**context);
    context->reset();  // destroys the device: leaked objects are reported now
    return *messages;
}

TEST_F(HostileAdf, UploadRefusesInvalidAdfsAndCreatesNothing) {
    std::size_t refused = 0, cases = 0;
    std::vector<Adf> bad(6, adf);
    bad[0].nodes[internal_nodes(adf)[1]] = kInternal | 0u;                             // cycle
    bad[1].corner_values[5] = kNaN;                                                    // NaN
    bad[2].leaf_corners[3] = std::uint32_t(adf.corner_count());                        // corner range
    bad[3].nodes[leaf_nodes(adf)[0]] = kLeafSurface | layout::FILE_NODE_PAYLOAD_MASK;  // leaf range
    bad[4].max_level = 2;                                                              // too deep
    bad[5].nodes.clear();                                                              // empty
    const std::vector<std::string> messages = run_with_context([&](Context& context) {
        for (const Adf& a : bad) {
            ++cases;
            auto gpu = upload_adf(context, a);
            if (!gpu) {
                ++refused;
                EXPECT_NE(gpu.message().find("invalid ADF"), std::string::npos) << gpu.message();
            } else {
                destroy_gpu_adf(context, *gpu);
            }
        }
        // A valid one still uploads after all that (the context is not left broken).
        auto good = upload_adf(context, adf);
        ASSERT_TRUE(good) << good.message();
        destroy_gpu_adf(context, *good);
    });
    for (const std::string& m : messages) ADD_FAILURE() << m;
    std::printf("hostile: %-34s cases %5zu  refused %5zu\n", "upload_adf of invalid in-memory ADFs", cases, refused);
    EXPECT_EQ(refused, cases);
}

TEST_F(HostileAdf, ControlALeakedUploadIsReported) {
    const std::vector<std::string> messages = run_with_context([&](Context& context) {
        auto gpu = upload_adf(context, adf);
        ASSERT_TRUE(gpu) << gpu.message();  // and deliberately not destroyed
    });
    EXPECT_FALSE(messages.empty()) << "the validation layer did not report leaked objects, so the "
                                      "upload test above proves less than it claims";
}

// Valid but hostile: every resealed bit flip that loads (a different ADF that passes every
// check: corner values, a leaf's kind, the max error, the bounding box changed) and every .adf
// input of the fuzz corpus that loads, uploaded and traced at 64x64 under the validation layer
// ("every loop is bounded, whatever the data"): each ray ends within the step budget it was
// given, with a hit at a finite depth and a unit normal or a clean miss, and the layer stays
// silent (checked after teardown by the end-of-test check). The name matches sanitize.sh's
// *Upload* (the GPU runs, where lavapipe's JIT leaks are not reported).
TEST_F(HostileAdf, ValidButHostileFilesUploadAndTraceWithinTheStepBudget) {
    std::vector<std::pair<std::string, Adf>> hostile;
    for (const Bytes& b : resealed_bit_flips(adf, file))
        if (auto loaded = parse_adf(b.data(), b.size()))
            hostile.emplace_back("a resealed bit flip", std::move(*loaded));
    const std::size_t flips = hostile.size();
    const std::filesystem::path corpus = std::filesystem::path(VKADF_SOURCE_DIR) / "tests/fuzz_corpus";
    std::vector<std::filesystem::path> inputs;
    for (const char* dir : {"adf", "regressions"})
        for (const auto& entry : std::filesystem::directory_iterator(corpus / dir))
            if (std::string(dir) == "adf" || entry.path().filename().string().rfind("adf-", 0) == 0)
                inputs.push_back(entry.path());
    std::sort(inputs.begin(), inputs.end());
    for (const auto& path : inputs) {
        std::ifstream in(path, std::ios::binary);
        Bytes b((std::istreambuf_iterator<char>(in)), {});
        if (b.size() >= 4) fix_crc(b);  // as fuzz_adf reads its inputs
        if (auto loaded = parse_adf(b.data(), b.size()))
            hostile.emplace_back(path.filename().string(), std::move(*loaded));
    }
    // Measured: 203 of the 600 flips load; 5 seeds and 1 regression of the corpus do.
    EXPECT_GE(flips, 190u);
    EXPECT_GE(hostile.size() - flips, 5u);

    auto context = test::validated_context();
    ASSERT_TRUE(context);
    auto tracer = Tracer::create(*context);
    ASSERT_TRUE(tracer.ok()) << tracer.message();
    const int size = 64;
    auto renderer = OffscreenRenderer::create(*context, *tracer.value(), size, size);
    ASSERT_TRUE(renderer.ok()) << renderer.message();
    TraceOptions options;
    options.stats = true;
    options.max_steps = 64;
    const Camera fallback = orbit_camera(*parse_orbit("orbit:30,20,1.6"), adf.bbox_min, adf.bbox_max);
    std::size_t traced = 0, refused = 0, hit_pixels = 0;
    std::uint32_t most_steps = 0, most_cells = 0;
    for (const auto& [what, a] : hostile) {
        auto gpu = upload_adf(*context, a);
        if (!gpu) {  // the GPU layout has limits of its own (layout.h); refusing is fine
            ++refused;
            EXPECT_FALSE(gpu.message().empty());
            continue;
        }
        ++traced;
        // Aimed at its own box, as `vkadf render` would be, where that makes a valid camera.
        Camera camera = orbit_camera(*parse_orbit("orbit:30,20,1.6"), a.bbox_min, a.bbox_max);
        if (!validate(camera)) camera = fallback;
        auto frame = renderer.value()->render(*gpu, camera, options);
        destroy_gpu_adf(*context, *gpu);
        ASSERT_TRUE(frame.ok()) << what << ": " << frame.message();
        for (std::size_t p = 0; p < frame->stats.size(); ++p) {
            const std::uint32_t steps = layout::stats_steps(frame->stats[p]);
            const std::uint32_t cells = layout::stats_cells(frame->stats[p]);
            most_steps = std::max(most_steps, steps);
            most_cells = std::max(most_cells, cells);
            // The walk's loops (trace.comp): at most max_steps steps; at most 4 max_steps
            // crossings and 4 max_steps surface leaves, plus the first.
            ASSERT_LE(steps, options.max_steps) << what;
            ASSERT_LE(cells, 8u * options.max_steps + 1u) << what;
            const float t = frame->depth[p];
            if (std::isinf(t) && t > 0) {
                ASSERT_EQ(frame->normal[p], glm::vec3(0.0f)) << what;
                continue;
            }
            ++hit_pixels;
            ASSERT_TRUE(std::isfinite(t) && t >= 0.0f) << what << ": depth " << t;
            ASSERT_NEAR(glm::length(frame->normal[p]), 1.0f, 1e-3f) << what;
        }
    }
    std::printf(
        "hostile: %-34s cases %5zu  traced %5zu  refused %zu  hit pixels %zu  most steps %u, cells %u "
        "per ray\n",
        "valid ADFs on the GPU (64x64)", hostile.size(), traced, refused, hit_pixels, most_steps, most_cells);
    EXPECT_GT(traced, hostile.size() / 2);
    EXPECT_GT(hit_pixels, 0u);
}

// ---- Broken glTF ------------------------------------------------------------------------------

// A minimal .glb writer: positions (and optional indices) in one BIN chunk, with the JSON of
// accessors and views open to editing so each case can break exactly one thing.
struct Glb {
    std::vector<glm::vec3> positions;
    std::vector<std::uint32_t> indices;
    // JSON overrides: when not empty they replace the generated member.
    std::string position_accessor, index_accessor, position_view, index_view, buffers, extra_node;
    std::size_t bin_trim = 0;  // bytes cut off the BIN chunk (a short buffer)
    bool no_bin = false;

    Bytes bytes() const {
        Bytes bin(positions.size() * 12);
        if (!positions.empty()) std::memcpy(bin.data(), positions.data(), bin.size());
        const std::size_t index_offset = bin.size();
        for (std::uint32_t i : indices)
            for (int b = 0; b < 4; ++b) bin.push_back(std::uint8_t(i >> (8 * b)));
        const std::size_t bin_size = bin.size();
        const std::string n = std::to_string(positions.size()), ni = std::to_string(indices.size());
        std::string accessors = position_accessor.empty()
                                    ? "{\"bufferView\":0,\"componentType\":5126,\"count\":" + n + ",\"type\":\"VEC3\"}"
                                    : position_accessor;
        std::string views = position_view.empty()
                                ? "{\"buffer\":0,\"byteOffset\":0,\"byteLength\":" + std::to_string(index_offset) + "}"
                                : position_view;
        std::string primitive = "{\"attributes\":{\"POSITION\":0}";
        if (!indices.empty() || !index_accessor.empty()) {
            accessors += "," + (index_accessor.empty() ? "{\"bufferView\":1,\"componentType\":5125,\"count\":" + ni +
                                                             ",\"type\":\"SCALAR\"}"
                                                       : index_accessor);
            views += "," + (index_view.empty() ? "{\"buffer\":0,\"byteOffset\":" + std::to_string(index_offset) +
                                                     ",\"byteLength\":" + std::to_string(bin_size - index_offset) + "}"
                                               : index_view);
            primitive += ",\"indices\":1";
        }
        primitive += "}";
        std::string json =
            "{\"asset\":{\"version\":\"2.0\"},\"scene\":0,\"scenes\":[{\"nodes\":[0]}],\"nodes\":[{\"mesh\":0" +
            extra_node + "}],\"meshes\":[{\"primitives\":[" + primitive + "]}],\"accessors\":[" + accessors +
            "],\"bufferViews\":[" + views +
            "],\"buffers\":" + (buffers.empty() ? "[{\"byteLength\":" + std::to_string(bin_size) + "}]" : buffers) +
            "}";
        while (json.size() % 4) json += ' ';
        bin.resize(bin.size() - std::min(bin_trim, bin.size()));
        while (bin.size() % 4) bin.push_back(0);
        Bytes out;
        auto u32 = [&](std::uint32_t v) {
            for (int i = 0; i < 4; ++i) out.push_back(std::uint8_t(v >> (8 * i)));
        };
        u32(0x46546C67);
        u32(2);
        u32(std::uint32_t(12 + 8 + json.size() + (no_bin ? 0 : 8 + bin.size())));
        u32(std::uint32_t(json.size()));
        u32(0x4E4F534A);
        out.insert(out.end(), json.begin(), json.end());
        if (!no_bin) {
            u32(std::uint32_t(bin.size()));
            u32(0x004E4942);
            out.insert(out.end(), bin.begin(), bin.end());
        }
        return out;
    }
};

const std::vector<glm::vec3> kTetra = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
const std::vector<std::uint32_t> kTetraIndices = {0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3};

Glb tetra() { return Glb{kTetra, kTetraIndices}; }

struct GltfTally {
    std::string name;
    std::size_t cases = 0, refused = 0;
    void expect_refused(const Glb& glb, const std::string& what) {
        ++cases;
        const Bytes b = glb.bytes();
        auto mesh = load_gltf_from_memory(b.data(), b.size(), "hostile.glb");
        if (!mesh) {
            ++refused;
            EXPECT_NE(mesh.message().find("hostile.glb"), std::string::npos) << mesh.message();
        } else {
            ADD_FAILURE() << name << ": " << what << " was accepted (" << mesh->triangles.size() << " triangles)";
        }
    }
    ~GltfTally() { std::printf("hostile: %-34s cases %5zu  refused %5zu\n", name.c_str(), cases, refused); }
};

TEST(HostileGltf, TheBaseLoads) {
    const Bytes b = tetra().bytes();
    auto mesh = load_gltf_from_memory(b.data(), b.size(), "tetra.glb");
    ASSERT_TRUE(mesh) << mesh.message();
    EXPECT_EQ(mesh->triangles.size(), 4u);
}

TEST(HostileGltf, MissingOrShortBuffers) {
    GltfTally t{"glTF missing/short buffers"};
    Glb g = tetra();
    g.no_bin = true;
    t.expect_refused(g, "no BIN chunk");
    for (std::size_t trim : {4, 12, 40, 60}) {
        g = tetra();
        g.bin_trim = trim;
        t.expect_refused(g, "BIN chunk short by " + std::to_string(trim));
    }
    for (const char* buffers : {"[]", "[{\"byteLength\":0}]", "[{\"byteLength\":48},{\"byteLength\":0}]",
                                "[{\"byteLength\":100000}]", "[{\"byteLength\":48,\"uri\":\"missing.bin\"}]",
                                "[{\"byteLength\":48,\"uri\":\"data:application/octet-stream;base64,AAAA\"}]",
                                "[{\"byteLength\":48,\"uri\":\"/etc/passwd\"}]"}) {
        g = tetra();
        g.buffers = buffers;
        t.expect_refused(g, std::string("buffers ") + buffers);
    }
    for (int buffer : {1, -1, 1000000}) {
        g = tetra();
        g.position_view = "{\"buffer\":" + std::to_string(buffer) + ",\"byteOffset\":0,\"byteLength\":48}";
        t.expect_refused(g, "view on buffer " + std::to_string(buffer));
    }
    EXPECT_EQ(t.refused, t.cases);
}

TEST(HostileGltf, AccessorsOutOfBounds) {
    GltfTally t{"glTF accessors out of bounds"};
    auto positions = [](const std::string& members) {
        return "{\"bufferView\":0,\"componentType\":5126,\"type\":\"VEC3\"," + members + "}";
    };
    for (const std::string members :
         {"\"count\":5", "\"count\":4,\"byteOffset\":4", "\"count\":4,\"byteOffset\":48",
          "\"count\":4,\"byteOffset\":4294967296", "\"count\":4,\"bufferView\":7", "\"count\":4,\"bufferView\":-1"}) {
        Glb g = tetra();
        g.position_accessor = positions(members);
        t.expect_refused(g, members);
    }
    for (const std::string view :
         {"{\"buffer\":0,\"byteOffset\":0,\"byteLength\":47}", "{\"buffer\":0,\"byteOffset\":60,\"byteLength\":48}",
          "{\"buffer\":0,\"byteOffset\":0,\"byteLength\":48,\"byteStride\":16}",
          "{\"buffer\":0,\"byteOffset\":0,\"byteLength\":48,\"byteStride\":8}",
          // byteOffset + byteLength wraps around 2^64: must not pass the bounds check.
          "{\"buffer\":0,\"byteOffset\":16,\"byteLength\":18446744073709551600}",
          "{\"buffer\":0,\"byteOffset\":18446744073709551600,\"byteLength\":48}"}) {
        Glb g = tetra();
        g.position_view = view;
        t.expect_refused(g, view);
    }
    for (const std::string view :
         {"{\"buffer\":0,\"byteOffset\":48,\"byteLength\":44}", "{\"buffer\":0,\"byteOffset\":60,\"byteLength\":48}"}) {
        Glb g = tetra();
        g.index_view = view;
        t.expect_refused(g, "indices " + view);
    }
    for (std::uint32_t bad_index : {4u, 255u, 0xFFFFFFFFu}) {
        Glb g = tetra();
        g.indices[5] = bad_index;
        t.expect_refused(g, "index " + std::to_string(bad_index));
    }
    EXPECT_EQ(t.refused, t.cases);
}

TEST(HostileGltf, AbsurdCounts) {
    GltfTally t{"glTF absurd counts"};
    for (const char* count : {"2147483647", "4294967296", "4611686018427387904", "18446744073709551615", "-1"}) {
        Glb g = tetra();
        g.position_accessor =
            std::string("{\"bufferView\":0,\"componentType\":5126,\"type\":\"VEC3\",\"count\":") + count + "}";
        t.expect_refused(g, std::string("position count ") + count);
        g = tetra();
        g.index_accessor =
            std::string("{\"bufferView\":1,\"componentType\":5125,\"type\":\"SCALAR\",\"count\":") + count + "}";
        t.expect_refused(g, std::string("index count ") + count);
    }
    EXPECT_EQ(t.refused, t.cases);
}

TEST(HostileGltf, NonFinitePositions) {
    GltfTally t{"glTF NaN/inf positions"};
    for (float v : {kNaN, kInf, -kInf})
        for (int vertex = 0; vertex < 4; ++vertex)
            for (int axis = 0; axis < 3; ++axis) {
                Glb g = tetra();
                g.positions[vertex][axis] = v;
                t.expect_refused(g, "a non-finite coordinate");
            }
    // Finite positions that overflow float after the node transform.
    for (const char* node : {",\"scale\":[1e39,1e39,1e39]", ",\"translation\":[1e39,0,0]",
                             ",\"matrix\":[1e200,0,0,0,0,1,0,0,0,0,1,0,0,0,0,1]"}) {
        Glb g = tetra();
        g.extra_node = node;
        t.expect_refused(g, node);
    }
    EXPECT_EQ(t.refused, t.cases);
}

TEST(HostileGltf, ZeroOrOnlyDegenerateTriangles) {
    GltfTally t{"glTF zero / degenerate triangles"};
    Glb g = tetra();
    g.indices = {0, 1};  // fewer than 3 indices
    t.expect_refused(g, "two indices");
    g = tetra();
    g.positions.resize(2);
    g.indices.clear();
    t.expect_refused(g, "two vertices, non-indexed");
    g = tetra();
    g.indices = {0, 0, 0, 1, 1, 1, 2, 2, 2};
    t.expect_refused(g, "repeated vertices");
    g = tetra();
    g.positions = {{0, 0, 0}, {1, 1, 1}, {2, 2, 2}, {3, 3, 3}};  // collinear
    t.expect_refused(g, "collinear triangles");
    g = tetra();
    g.positions = {{5, 5, 5}, {5, 5, 5}, {5, 5, 5}, {5, 5, 5}};  // all in one point
    t.expect_refused(g, "a single point");
    EXPECT_EQ(t.refused, t.cases);
}

// 1e30 coordinates: the whole pipeline either works (finite, correctly scaled distances) or
// fails with a clear error; never NaN in the ADF.
TEST(HostileGltf, HugeCoordinatesGiveFiniteAdfOrError) {
    for (float scale : {1e30f, 1e-30f}) {
        Glb g = tetra();
        for (glm::vec3& p : g.positions) p *= scale;
        const Bytes b = g.bytes();
        auto mesh = load_gltf_from_memory(b.data(), b.size(), "huge.glb");
        if (!mesh) {
            std::printf("hostile: scale %g refused by the loader: %s\n", scale, mesh.message().c_str());
            continue;
        }
        auto oracle = DistanceOracle::create(*mesh);
        if (!oracle) {
            std::printf("hostile: scale %g refused by the oracle: %s\n", scale, oracle.message().c_str());
            EXPECT_FALSE(oracle.message().empty());
            continue;
        }
        // The exact distance from the centroid of the unit tetra is 1/(4*sqrt(3))... for the
        // face x+y+z=1 it is (1 - 3/4)/sqrt(3); the coordinate faces give 1/4. Minimum: 0.1443.
        const DistanceSample s = (*oracle)->query(glm::dvec3(0.25 * scale));
        EXPECT_TRUE(std::isfinite(s.distance)) << "scale " << scale;
        EXPECT_NEAR(s.distance / scale, -0.25 / std::sqrt(3.0), 1e-4) << "scale " << scale;
        BuildParams params;
        params.max_level = 3;
        auto adf = build_adf(**oracle, params);
        if (!adf) {
            std::printf("hostile: scale %g refused by the builder: %s\n", scale, adf.message().c_str());
            EXPECT_FALSE(adf.message().empty());
            continue;
        }
        EXPECT_TRUE(validate(*adf)) << validate(*adf).message();
        std::size_t bad = 0;
        for (float v : adf->corner_values) bad += !std::isfinite(v);
        EXPECT_EQ(bad, 0u) << "scale " << scale;
        const float d = sample(*adf, glm::vec3(0.25f * scale));
        EXPECT_TRUE(std::isfinite(d)) << "scale " << scale;
        std::printf("hostile: scale %g: ADF with %zu leaves, d(centroid)/scale = %g\n", scale, adf->leaf_count(),
                    double(d) / scale);
    }
}

// Found by fuzz_gltf (tests/fuzz_corpus/regressions/gltf-huge-coordinate-infinite-distance): a
// square strip with one coordinate at -8.1e28 loads (it is finite), and the distance oracle
// then answers -inf/inf: squared distances overflow float inside the BVH query. Correct
// behaviour: a finite distance, or DistanceOracle::create refusing such coordinates clearly.
TEST(HostileGltf, FuzzRegressionHugeCoordinate) {
    std::ifstream in(
        std::string(VKADF_SOURCE_DIR) + "/tests/fuzz_corpus/regressions/gltf-huge-coordinate-infinite-distance",
        std::ios::binary);
    const Bytes b((std::istreambuf_iterator<char>(in)), {});
    ASSERT_FALSE(b.empty());
    auto mesh = load_gltf_from_memory(b.data(), b.size(), "regression.gltf");
    if (!mesh) return;  // refusing it in the loader is also correct
    auto oracle = DistanceOracle::create(*mesh);
    if (!oracle) return;
    for (const glm::dvec3& p : {glm::dvec3(0.5), glm::dvec3(mesh->bbox_min), glm::dvec3(mesh->bbox_max)})
        EXPECT_TRUE(std::isfinite((*oracle)->query(p).distance)) << "at " << p.x << "," << p.y << "," << p.z;
}

// Found by fuzz_gltf (tests/fuzz_corpus/regressions/gltf-winding-number-unbounded-memory): a
// 12-triangle open cube whose coordinates range from 1e-44 to 7.9e34. The winding-number
// set-up bisects long edges down to 4x the median longest edge (here tiny); once an edge is a
// few float ulps long at 1e34 its midpoint equals an endpoint, the bisection stops making
// progress without producing leaves, and the work stack grows until memory runs out (> 2 GB
// in 7 s under the fuzzer). Correct behaviour: create() returns, with an oracle or an Error,
// within a modest amount of memory (capped here at 256 MiB, which throws instead).
// Found by fuzz_gltf (tests/fuzz_corpus/regressions/gltf-glb-buffer-byte-length-zero): tinygltf
// 2.7 throws std::out_of_range for a .glb buffer without a uri whose byteLength is 0. The loader
// must refuse it with a message that names the buffer, whether or not the JSON needs the pre-pass
// (this one names EXT_mesh_gpu_instancing, so it takes it).
TEST(HostileGltf, FuzzRegressionEmptyEmbeddedBuffer) {
    std::ifstream in(std::string(VKADF_SOURCE_DIR) + "/tests/fuzz_corpus/regressions/gltf-glb-buffer-byte-length-zero",
                     std::ios::binary);
    const Bytes b((std::istreambuf_iterator<char>(in)), {});
    ASSERT_FALSE(b.empty());
    auto scene = load_gltf_scene_from_memory(b.data(), b.size(), "regression.glb");
    ASSERT_FALSE(scene);
    EXPECT_NE(scene.message().find("buffer 0 has no uri and byteLength 0"), std::string::npos) << scene.message();

    Glb g = tetra();
    g.buffers = "[{\"byteLength\":0}]";
    const Bytes plain = g.bytes();
    auto mesh = load_gltf_from_memory(plain.data(), plain.size(), "plain.glb");
    ASSERT_FALSE(mesh);
    EXPECT_NE(mesh.message().find("buffer 0 has no uri and byteLength 0"), std::string::npos) << mesh.message();
}

TEST(HostileGltf, FuzzRegressionWindingNumberMemory) {
    std::ifstream in(
        std::string(VKADF_SOURCE_DIR) + "/tests/fuzz_corpus/regressions/gltf-winding-number-unbounded-memory",
        std::ios::binary);
    const Bytes b((std::istreambuf_iterator<char>(in)), {});
    ASSERT_FALSE(b.empty());
    auto mesh = load_gltf_from_memory(b.data(), b.size(), "regression.glb");
    if (!mesh) return;  // refusing it in the loader is also correct
    EXPECT_EQ(mesh->triangles.size(), 12u);
    bool exhausted = false;
    g_cap = g_live.load() + (std::size_t(256) << 20);
    try {
        auto oracle = DistanceOracle::create(*mesh);
        if (!oracle) std::printf("hostile: refused: %s\n", oracle.message().c_str());
    } catch (const std::bad_alloc&) {
        exhausted = true;
    }
    g_cap = 0;
    EXPECT_FALSE(exhausted) << "DistanceOracle::create needed more than 256 MiB for a 12-triangle mesh";
}

// Open and self-intersecting meshes have no consistent inside by pseudonormals: automatic must
// pick the generalized winding number, and the signs must be right.
TEST(HostileGltf, OpenAndSelfIntersectingMeshesUseWindingNumbers) {
    // Open: the tetra without its slanted face.
    {
        Mesh open;
        open.positions = kTetra;
        open.triangles = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}};
        open.bbox_min = glm::vec3(0.0f);
        open.bbox_max = glm::vec3(1.0f);
        open.source = "open tetra";
        EXPECT_FALSE(analyze_topology(open).closed());
        auto oracle = DistanceOracle::create(open);
        ASSERT_TRUE(oracle) << oracle.message();
        EXPECT_EQ((*oracle)->sign_method(), SignMethod::winding_number);
        BuildParams params;
        params.max_level = 3;
        auto adf = build_adf(**oracle, params);
        ASSERT_TRUE(adf) << adf.message();
        EXPECT_TRUE(validate(*adf));
    }
    // Self-intersecting: two interpenetrating unit cubes, each closed. At p = (0.3, 0.6, 0.6)
    // (inside the first cube only) the closest face is the second cube's x = 0.5 face, which
    // lies inside the first cube and faces -x: a pseudonormal sign says "outside", wrongly.
    {
        Mesh mesh;
        mesh.source = "two cubes";
        const std::vector<std::uint32_t> cube = {0, 2, 1, 1, 2, 3, 4, 5, 6, 5, 7, 6, 0, 1, 4, 1, 5, 4,
                                                 2, 6, 3, 3, 6, 7, 0, 4, 2, 2, 4, 6, 1, 3, 5, 3, 7, 5};
        for (float offset : {0.0f, 0.5f}) {
            const std::uint32_t base = std::uint32_t(mesh.positions.size());
            for (int v = 0; v < 8; ++v)
                mesh.positions.push_back(glm::vec3(v & 1, (v >> 1) & 1, (v >> 2) & 1) + glm::vec3(offset));
            for (std::size_t i = 0; i < cube.size(); i += 3)
                mesh.triangles.push_back(glm::uvec3(base + cube[i], base + cube[i + 1], base + cube[i + 2]));
        }
        mesh.bbox_min = glm::vec3(0.0f);
        mesh.bbox_max = glm::vec3(1.5f);
        auto oracle = DistanceOracle::create(mesh);
        ASSERT_TRUE(oracle) << oracle.message();
        const DistanceSample s = (*oracle)->query(glm::dvec3(0.3, 0.6, 0.6));
        EXPECT_NEAR(std::fabs(s.distance), 0.2, 1e-9);
        EXPECT_LT(s.distance, 0.0) << "a point inside the first cube is reported outside (sign method "
                                   << to_string((*oracle)->sign_method()) << ")";
        EXPECT_EQ((*oracle)->sign_method(), SignMethod::winding_number)
            << "closed by edge count, but self-intersecting: pseudonormal signs are wrong here";
    }
}

}  // namespace
}  // namespace vkadf

namespace vkadf {
namespace {

// Every input the fuzzers saved, replayed with the fuzz targets' own properties, so a fixed bug
// stays fixed in the ordinary test suite (fuzz_adf re-seals the CRC of its inputs; so does this).
TEST(FuzzRegressions, SavedInputsKeepTheFuzzersProperties) {
    const std::filesystem::path dir = std::filesystem::path(VKADF_SOURCE_DIR) / "tests/fuzz_corpus/regressions";
    std::size_t adf_cases = 0, adf_bad = 0, gltf_cases = 0, gltf_bad = 0;
    for (const auto& entry : std::filesystem::directory_iterator(dir)) {
        const std::string name = entry.path().filename().string();
        std::ifstream in(entry.path(), std::ios::binary);
        Bytes b((std::istreambuf_iterator<char>(in)), {});
        if (name.rfind("adf-", 0) == 0) {
            ++adf_cases;
            if (b.size() >= 4) fix_crc(b);
            auto adf = parse_adf(b.data(), b.size());
            if (!adf) continue;
            bool bad = !validate(*adf);
            const glm::vec3 lo(adf->root_min), side(float(adf->root_size));
            for (float f : {0.0f, 0.5f, 1.0f}) bad |= !std::isfinite(sample(*adf, lo + side * f));
            adf_bad += bad;
            EXPECT_FALSE(bad) << name << ": loaded, but gives non-finite samples";
        } else if (name.rfind("gltf-", 0) == 0) {
            ++gltf_cases;
            auto mesh = load_gltf_from_memory(b.data(), b.size(), name);
            if (!mesh || mesh->triangles.size() > 256) continue;
            // Capped: one saved input makes the oracle's set-up allocate without bound.
            Result<std::unique_ptr<DistanceOracle>> oracle = Error{"not created"};
            g_cap = g_live.load() + (std::size_t(256) << 20);
            try {
                oracle = DistanceOracle::create(*mesh);
            } catch (const std::bad_alloc&) {
                g_cap = 0;
                ++gltf_bad;
                ADD_FAILURE() << name << ": DistanceOracle::create needed more than 256 MiB";
                continue;
            }
            g_cap = 0;
            if (!oracle) continue;
            const glm::dvec3 lo(mesh->bbox_min), hi(mesh->bbox_max);
            bool bad = false;
            for (const glm::dvec3& p : {0.5 * (lo + hi), lo, hi}) bad |= !std::isfinite((*oracle)->query(p).distance);
            gltf_bad += bad;
            EXPECT_FALSE(bad) << name << ": loaded, but the oracle gives non-finite distances";
        }
    }
    std::printf("hostile: %-34s cases %5zu  still failing %zu\n", "fuzz regressions (adf)", adf_cases, adf_bad);
    std::printf("hostile: %-34s cases %5zu  still failing %zu\n", "fuzz regressions (glTF)", gltf_cases, gltf_bad);
}

}  // namespace
}  // namespace vkadf
