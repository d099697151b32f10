// The GPU's form of an ADF (gpu_layout.h). Two steps:
//  1. The octree loses its leaves: every internal node keeps the kinds of its 8 children and
//     the index of its first internal child. A leaf is then known by its position alone.
//  2. The corners of all leaves go into a perfect hash keyed by position (hash and
//     displace: keys are grouped into buckets by one hash; each bucket gets the first 16-bit
//     seed for which a second hash sends all its keys to free slots; the largest buckets go
//     first, while the table is empty). This replaces 8 corner indices per leaf (32 bytes)
//     by about 0.5 bytes of seeds per corner plus the few free slots.
#include "format/gpu_layout.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <limits>
#include <numeric>
#include <string>

#include <glm/gtc/packing.hpp>

#include "util/key_table.h"
#include "util/parallel.h"
#include "vkadf/reconstruct.h"

namespace vkadf {

namespace L = layout;

namespace {

constexpr std::uint32_t kSeedCount = 1u << 16;
constexpr double kKeysPerBucket = 4.0;

// uints per slot, times 2 (a trilinear slot is half a uint): layout.h, "Corner samples".
std::uint32_t words_per_slot_x2(Mode mode, Gradients gradients) {
    return L::slot_halves(std::uint32_t(mode), std::uint32_t(gradients));
}

std::uint32_t kind_of(std::uint32_t word) {
    switch (L::file_node_type(word)) {
        case L::FILE_NODE_INTERNAL: return L::KIND_INTERNAL;
        case L::FILE_NODE_SURFACE: return L::KIND_SURFACE;
        default: return L::KIND_EMPTY;
    }
}

struct Key {
    std::uint32_t x, y, z;
    std::uint64_t packed() const { return x | (std::uint64_t(y) << 13) | (std::uint64_t(z) << 26); }
};

// The perfect hash of `keys` into `slot_count` slots; false if some bucket finds no seed.
bool build_hash(const std::vector<Key>& keys, std::uint32_t bucket_count, std::uint32_t slot_count,
                std::vector<std::uint32_t>& seeds, std::vector<std::uint32_t>& slot_of_key) {
    const std::size_t n = keys.size();
    std::vector<std::uint32_t> bucket_of(n), bucket_size(bucket_count, 0);
    for (std::size_t i = 0; i < n; ++i) {
        bucket_of[i] = L::reduce_range(L::corner_hash(keys[i].x, keys[i].y, keys[i].z, 0u), bucket_count);
        ++bucket_size[bucket_of[i]];
    }
    // Keys grouped by bucket (counting sort), buckets ordered largest first.
    std::vector<std::uint32_t> start(bucket_count + 1, 0);
    for (std::uint32_t b = 0; b < bucket_count; ++b) start[b + 1] = start[b] + bucket_size[b];
    std::vector<std::uint32_t> members(n), fill(start.begin(), start.end() - 1);
    for (std::size_t i = 0; i < n; ++i) members[fill[bucket_of[i]]++] = std::uint32_t(i);
    // The keys themselves in that order too: the seed search below rereads a bucket's keys
    // for every seed it tries, and read through `members` they were scattered over memory.
    std::vector<Key> member_keys(n);
    for (std::size_t m = 0; m < n; ++m) member_keys[m] = keys[members[m]];
    std::vector<std::uint32_t> order(bucket_count);
    std::iota(order.begin(), order.end(), 0u);
    // Ties by index, so the order (and with it the table) is the same on every run.
    std::sort(order.begin(), order.end(), [&](std::uint32_t a, std::uint32_t b) {
        return bucket_size[a] != bucket_size[b] ? bucket_size[a] > bucket_size[b] : a < b;
    });

    seeds.assign(bucket_count, 0);
    slot_of_key.assign(n, 0);
    std::vector<std::uint8_t> taken(slot_count, 0);
    std::vector<std::uint32_t> slots;
    for (std::uint32_t b : order) {
        if (bucket_size[b] == 0) break;
        bool placed = false;
        for (std::uint32_t seed = 0; seed < kSeedCount && !placed; ++seed) {
            slots.clear();
            placed = true;
            for (std::uint32_t m = start[b]; m < start[b + 1]; ++m) {
                const Key& k = member_keys[m];
                const std::uint32_t s = L::reduce_range(L::corner_hash(k.x, k.y, k.z, seed + 1u), slot_count);
                if (taken[s] || std::find(slots.begin(), slots.end(), s) != slots.end()) {
                    placed = false;
                    break;
                }
                slots.push_back(s);
            }
            if (placed) {
                seeds[b] = seed;
                for (std::uint32_t m = start[b]; m < start[b + 1]; ++m) {
                    const std::uint32_t s = slots[m - start[b]];
                    taken[s] = 1;
                    slot_of_key[members[m]] = s;
                }
            }
        }
        if (!placed) return false;
    }
    return true;
}

std::uint32_t pack_half(float value) { return glm::packHalf1x16(value); }

// The words of a corner's slot (layout.h: "Corner samples") from its decoded values; a trilinear
// slot's one half in the low bits of w[0]. Returns how many words it wrote.
std::uint32_t slot_words(Mode mode, Gradients gradients, const float* v, std::uint32_t* w) {
    if (mode == Mode::trilinear) {
        w[0] = pack_half(v[0]);
        return 1;
    }
    std::uint32_t n = 0;
    if (gradients == Gradients::fp16) {
        w[n++] = pack_half(v[0]) | (pack_half(v[1]) << 16);
        w[n++] = pack_half(v[2]) | (pack_half(v[3]) << 16);
    } else {
        w[n++] = pack_half(v[0]) | (std::uint32_t(encode_octahedral({v[1], v[2], v[3]})) << 16);
    }
    if (mode == Mode::tricubic) {
        w[n++] = pack_half(v[4]) | (pack_half(v[5]) << 16);
        w[n++] = pack_half(v[6]) | (pack_half(v[7]) << 16);
    }
    return n;
}

}  // namespace

float round_to_fp16(float value) {
    return glm::unpackHalf1x16(glm::packHalf1x16(glm::clamp(value, -65504.0f, 65504.0f)));
}

glm::vec3 decode_octahedral(std::uint32_t code) {
    return L::decode_octahedral(L::octahedral_coordinates(code << 16));  // the code's place in a slot word
}

std::uint16_t encode_octahedral(glm::vec3 n) {
    const glm::vec3 original = n;
    const float l1 = std::abs(n.x) + std::abs(n.y) + std::abs(n.z);
    if (!(l1 > 0.0f)) return 0;  // no direction: +z
    n /= l1;
    const glm::vec3 unit = glm::normalize(n);
    // The best of the 4 codes around the folded point (Cigolle et al. 2014, "precise"
    // octahedral encoding); a code whose decoding is `original` exactly wins, so quantizing
    // a quantized gradient gives it back unchanged.
    std::uint16_t best = 0;
    float best_dot = -2.0f;
    bool exact = false;
    auto consider = [&](glm::vec2 p) {
        const glm::vec2 q = glm::clamp(p, -1.0f, 1.0f) * L::OCT_STEPS;
        for (int dy = 0; dy < 2 && !exact; ++dy)
            for (int dx = 0; dx < 2 && !exact; ++dx) {
                const int u = std::clamp(int(std::floor(q.x)) + dx, -127, 127);
                const int v = std::clamp(int(std::floor(q.y)) + dy, -127, 127);
                const std::uint16_t code = std::uint16_t((u & 0xFF) | ((v & 0xFF) << 8));
                const glm::vec3 decoded = decode_octahedral(code);
                const float d = glm::dot(glm::normalize(decoded), unit);
                exact = decoded == original;
                if (exact || d > best_dot) best_dot = d, best = code;
            }
    };
    auto fold = [&](float sx, float sy) { return glm::vec2((1.0f - std::abs(n.y)) * sx, (1.0f - std::abs(n.x)) * sy); };
    if (n.z >= 0.0f) {
        consider(glm::vec2(n.x, n.y));
    } else {
        const float sx = n.x >= 0.0f ? 1.0f : -1.0f, sy = n.y >= 0.0f ? 1.0f : -1.0f;
        consider(fold(sx, sy));
        // The lower half folds by the signs of x and y: where one is almost 0, the code
        // across the fold decodes to nearly the same vector and may be the one that was stored.
        const bool x_zero = std::abs(n.x) < 1e-5f, y_zero = std::abs(n.y) < 1e-5f;
        if (x_zero) consider(fold(-sx, sy));
        if (y_zero) consider(fold(sx, -sy));
        if (x_zero && y_zero) consider(fold(-sx, -sy));
    }
    return best;
}

void quantize_corner(Mode mode, Gradients gradients, float* v) {
    const std::uint32_t n = values_per_corner(mode);
    const bool octahedral = mode != Mode::trilinear && gradients == Gradients::oct16;
    for (std::uint32_t i = 0; i < n; ++i)
        if (!(octahedral && i >= 1 && i <= 3)) v[i] = round_to_fp16(v[i]);
    if (!octahedral) return;
    const glm::vec3 g = decode_octahedral(encode_octahedral(glm::vec3(v[1], v[2], v[3])));
    v[1] = g.x, v[2] = g.y, v[3] = g.z;
}

void quantize_corners(Adf& adf) {
    const std::uint32_t n = values_per_corner(adf.mode);
    for (std::size_t i = 0; i + n <= adf.corner_values.size(); i += n)
        quantize_corner(adf.mode, adf.gradients, &adf.corner_values[i]);
}

Result<GpuLayout> encode_gpu_layout(const Adf& adf, CornerPath corner_path) {
    GpuLayout gpu;
    gpu.corner_path = corner_path;
    const std::size_t count = adf.nodes.size();

    // 1. Positions of all nodes (breadth-first, so a parent is always done before its children)
    // and the rank of each internal node among internal nodes.
    std::vector<std::uint8_t> level(count, 0);
    std::vector<glm::uvec3> cell(count, glm::uvec3(0));
    std::vector<std::uint32_t> rank(count, 0);
    std::vector<std::uint32_t> parent_rank(count, 0);  // a root leaf's: 0 (layout.h)
    std::uint32_t internal = 0;
    for (std::size_t i = 0; i < count; ++i) {
        const std::uint32_t word = adf.nodes[i];
        if (kind_of(word) != L::KIND_INTERNAL) continue;
        rank[i] = internal++;
        const std::uint32_t first = L::file_node_payload(word);
        for (std::uint32_t c = 0; c < 8; ++c) {
            parent_rank[first + c] = rank[i];
            level[first + c] = std::uint8_t(level[i] + 1);
            cell[first + c] = 2u * cell[i] + glm::uvec3(c & 1u, (c >> 1) & 1u, (c >> 2) & 1u);
        }
    }
    // Which surface leaves are clear (layout.h: KIND_CLEAR): their bound, from the corners as the
    // GPU decodes them, above the max error (the float the header holds, which the tracer compares
    // its hit epsilon with), by more than the float rounding of the GPU's evaluation.
    const float max_error = float(std::clamp(adf.max_error, double(std::numeric_limits<float>::min()), 1.0));
    const std::uint32_t per_corner = values_per_corner(adf.mode);
    // The corner values as the GPU decodes them, quantized once per corner (on all threads: the
    // octahedral encoding is most of the work): for the bound here and for the slots below.
    std::vector<float> decoded(adf.corner_values);
    parallel_for(adf.corner_count(), 4096, [&](std::size_t begin, std::size_t end) {
        for (std::size_t c = begin; c < end; ++c) quantize_corner(adf.mode, adf.gradients, &decoded[c * per_corner]);
    });
    auto decoded_corner = [&](std::uint32_t corner) { return &decoded[std::size_t(corner) * per_corner]; };
    std::vector<std::uint8_t> clear(count, 0);
    parallel_for(count, 4096, [&](std::size_t begin, std::size_t end) {
        for (std::size_t i = begin; i < end; ++i) {
            const std::uint32_t word = adf.nodes[i];
            if (kind_of(word) != L::KIND_SURFACE) continue;
            const std::uint32_t leaf = L::file_node_payload(word);
            const CellSamples samples =
                cell_samples(adf.mode, decoded.data(), &adf.leaf_corners[8 * std::size_t(leaf)]);
            double largest = 0.0;
            for (float f : samples.f) largest = std::max(largest, double(std::fabs(f)));
            const float h = 1.0f / float(1u << level[i]);
            const double rounding = 1e-5 * (largest + h);
            clear[i] = cell_lower_bound(adf.mode, samples, h) > double(max_error) + rounding;
        }
    });
    auto gpu_kind = [&](std::size_t i) {
        const std::uint32_t kind = kind_of(adf.nodes[i]);
        return kind == L::KIND_SURFACE && clear[i] ? L::KIND_CLEAR : kind;
    };
    gpu.clear_leaves = std::size_t(std::count(clear.begin(), clear.end(), std::uint8_t(1)));

    // The entry grid: every cell of ENTRY_LEVEL gets the internal node at that cell, or the leaf
    // (of that level or coarser) that covers it.
    constexpr std::uint32_t S = L::ENTRY_LEVEL, side = L::ENTRY_SIDE;
    gpu.entries.assign(L::ENTRY_CELLS, 0u);
    for (std::size_t i = 0; i < count; ++i) {
        const std::uint32_t kind = gpu_kind(i);
        if (level[i] > S || (kind == L::KIND_INTERNAL && level[i] < S)) continue;
        const std::uint32_t entry = L::entry_word(kind, level[i], kind == L::KIND_INTERNAL ? rank[i] : parent_rank[i]);
        const std::uint32_t span = 1u << (S - level[i]);
        const glm::uvec3 first = cell[i] * span;
        for (std::uint32_t z = 0; z < span; ++z)
            for (std::uint32_t y = 0; y < span; ++y)
                for (std::uint32_t x = 0; x < span; ++x)
                    gpu.entries[(first.x + x) + side * ((first.y + y) + side * (first.z + z))] = entry;
    }
    gpu.nodes.reserve(internal);
    for (std::size_t i = 0; i < count; ++i) {
        const std::uint32_t word = adf.nodes[i];
        if (kind_of(word) != L::KIND_INTERNAL) continue;
        const std::uint32_t first = L::file_node_payload(word);
        glm::uvec2 node(0u, 0u);
        bool any_internal = false;
        for (std::uint32_t c = 0; c < 8; ++c) {
            const std::uint32_t kind = gpu_kind(first + c);
            node.x = L::child_kinds_with(node.x, c, kind);
            if (kind == L::KIND_INTERNAL && !any_internal) node.y = rank[first + c], any_internal = true;
        }
        gpu.nodes.push_back(node);
    }

    // 2. The corners of every leaf, by position on the MAX_LEVEL grid. Primary rays cross empty
    // leaves without them, but occlusion, shadows and queries read distances everywhere: without
    // an empty leaf's corners they would jump at its faces.
    std::vector<Key> keys;
    std::vector<std::uint32_t> key_corner;  // corner index of each key
    KeyTable key_index;                     // packed key -> its index in keys
    for (std::size_t i = 0; i < count; ++i) {
        const std::uint32_t word = adf.nodes[i];
        if (kind_of(word) == L::KIND_INTERNAL) continue;
        const std::uint32_t leaf = L::file_node_payload(word);
        const std::uint32_t shift = L::MAX_LEVEL - level[i];
        for (std::uint32_t c = 0; c < 8; ++c) {
            const glm::uvec3 p = (cell[i] + glm::uvec3(c & 1u, (c >> 1) & 1u, (c >> 2) & 1u)) << shift;
            const Key key{p.x, p.y, p.z};
            const std::uint32_t corner = adf.leaf_corners[8 * std::size_t(leaf) + c];
            const auto [index, inserted] = key_index.find_or_insert(key.packed(), std::uint32_t(keys.size()));
            if (inserted) {
                keys.push_back(key);
                key_corner.push_back(corner);
            } else if (key_corner[index] != corner &&
                       !std::equal(&adf.corner_values[std::size_t(corner) * per_corner],
                                   &adf.corner_values[std::size_t(corner + 1) * per_corner],
                                   &adf.corner_values[std::size_t(key_corner[index]) * per_corner])) {
                return Error{"cannot put the ADF on the GPU: two leaves give different values to the corner at (" +
                             std::to_string(p.x) + ", " + std::to_string(p.y) + ", " + std::to_string(p.z) +
                             ") of the level-" + std::to_string(L::MAX_LEVEL) + " grid; corners must be shared"};
            }
        }
    }
    gpu.stored_corners = keys.size();

    if (corner_path == CornerPath::image) {
        // 3'. The bricks: each leaf's 8 corners into its parent's brick (layout.h), as the words
        // their hash slots would hold.
        const std::uint32_t halves = L::brick_corner_halves(std::uint32_t(adf.mode), std::uint32_t(adf.gradients));
        constexpr std::uint32_t corners_per_brick = L::BRICK_SIDE * L::BRICK_SIDE * L::BRICK_SIDE;
        gpu.brick_count = std::max(internal, 1u);
        gpu.bricks.assign(std::size_t(gpu.brick_count) * corners_per_brick * halves, 0);
        for (std::size_t i = 0; i < count; ++i) {
            const std::uint32_t word = adf.nodes[i];
            if (kind_of(word) == L::KIND_INTERNAL) continue;
            const std::uint32_t leaf = L::file_node_payload(word);
            const glm::uvec3 offset = cell[i] & 1u;
            for (std::uint32_t c = 0; c < 8; ++c) {
                const glm::uvec3 at = offset + glm::uvec3(c & 1u, (c >> 1) & 1u, (c >> 2) & 1u);
                const std::size_t texel = std::size_t(parent_rank[i]) * corners_per_brick + at.x +
                                          L::BRICK_SIDE * (at.y + L::BRICK_SIDE * at.z);
                std::uint32_t words[4] = {0, 0, 0, 0};
                slot_words(adf.mode, adf.gradients, decoded_corner(adf.leaf_corners[8 * std::size_t(leaf) + c]), words);
                for (std::uint32_t h = 0; h < halves; ++h)
                    gpu.bricks[texel * halves + h] = std::uint16_t(words[h / 2] >> (16 * (h & 1u)));
            }
        }
    }

    // 3. The hash: a full table first, a little emptier on each failure.
    if (corner_path == CornerPath::image) {
        gpu.header.tree = glm::uvec4(gpu_kind(0), internal, adf.max_level, std::uint32_t(adf.mode));
        gpu.header.hash = glm::uvec4(0u, 0u, std::uint32_t(adf.gradients), glm::floatBitsToUint(max_error));
        return gpu;
    }
    const std::size_t n = std::max<std::size_t>(keys.size(), 1);
    const std::uint32_t bucket_count = std::uint32_t(std::max<double>(1.0, std::ceil(double(n) / kKeysPerBucket)));
    std::vector<std::uint32_t> seeds, slot_of_key;
    std::uint32_t slot_count = 0;
    bool found = false;
    for (double load : {0.98, 0.95, 0.9, 0.8, 0.6}) {
        slot_count = std::uint32_t(std::ceil(double(n) / load)) + 1;
        if (build_hash(keys, bucket_count, slot_count, seeds, slot_of_key)) {
            found = true;
            break;
        }
    }
    if (!found) return Error{"cannot put the ADF on the GPU: no perfect hash of its corners was found"};

    gpu.header.tree = glm::uvec4(gpu_kind(0), internal, adf.max_level, std::uint32_t(adf.mode));
    // The max error as a float the tracer can use (computed above): a valid ADF's may lie
    // outside float range (1e-300 would round to 0), and above the root's side it means nothing more.
    gpu.header.hash =
        glm::uvec4(bucket_count, slot_count, std::uint32_t(adf.gradients), glm::floatBitsToUint(max_error));
    gpu.buckets.assign((bucket_count + 1) / 2, 0u);
    for (std::uint32_t b = 0; b < bucket_count; ++b) gpu.buckets[b / 2] |= seeds[b] << (16 * (b & 1u));

    // 4. The slots, quantized (layout.h: "Corner samples").
    const std::uint32_t x2 = words_per_slot_x2(adf.mode, adf.gradients);
    gpu.corners.assign((std::size_t(slot_count) * x2 + 1) / 2, 0u);
    std::vector<float> v(per_corner);
    for (std::size_t k = 0; k < keys.size(); ++k) {
        std::copy_n(decoded_corner(key_corner[k]), per_corner, v.data());
        const std::uint32_t s = slot_of_key[k];
        if (adf.mode == Mode::trilinear) {
            gpu.corners[s / 2] |= pack_half(v[0]) << (16 * (s & 1u));
            continue;
        }
        slot_words(adf.mode, adf.gradients, v.data(), &gpu.corners[std::size_t(s) * x2 / 2]);
    }
    return gpu;
}

// The shaders read the node buffer as uvec2 texels (layout.h): the header and the entry grid
// must fill whole texels.
static_assert(sizeof(L::AdfHeader) == 8 * L::HEADER_TEXELS && L::ENTRY_CELLS % 2 == 0);

std::vector<std::uint8_t> GpuLayout::node_buffer() const {
    std::vector<std::uint8_t> bytes(node_bytes());
    std::uint8_t* at = bytes.data();
    std::memcpy(at, &header, sizeof(header));
    std::memcpy(at += sizeof(header), entries.data(), entries.size() * 4);
    std::memcpy(at + entries.size() * 4, nodes.data(), nodes.size() * sizeof(glm::uvec2));
    return bytes;
}

std::vector<std::uint32_t> occupied_cells(const GpuLayout& gpu) {
    constexpr std::uint32_t side = 1u << OCCUPANCY_LEVEL;
    std::vector<bool> occupied(side * side * side, false);
    for (std::uint32_t e = 0; e < gpu.entries.size(); ++e) {
        const std::uint32_t entry = gpu.entries[e], kind = L::entry_kind(entry);
        if (kind == L::KIND_EMPTY) continue;
        const glm::uvec3 cell{e % L::ENTRY_SIDE, (e / L::ENTRY_SIDE) % L::ENTRY_SIDE,
                              e / (L::ENTRY_SIDE * L::ENTRY_SIDE)};
        for (std::uint32_t c = 0; c < 8; ++c) {
            // A surface leaf covers all 8 sub-cells; an internal node says which of its children can.
            if (kind == L::KIND_INTERNAL && L::child_kind(gpu.nodes[L::entry_node(entry)].x, c) == L::KIND_EMPTY)
                continue;
            const glm::uvec3 sub = 2u * cell + glm::uvec3(c & 1u, (c >> 1) & 1u, (c >> 2) & 1u);
            occupied[sub.x + side * (sub.y + side * sub.z)] = true;
        }
    }
    std::vector<std::uint32_t> cells;
    for (std::uint32_t i = 0; i < occupied.size(); ++i)
        if (occupied[i]) cells.push_back(occupied_cell_code({i % side, (i / side) % side, i / (side * side)}));
    return cells;
}

void occupied_box(const std::vector<std::uint32_t>& cells, glm::dvec3& lo, glm::dvec3& hi) {
    const double side = 1.0 / double(1u << OCCUPANCY_LEVEL);
    lo = glm::dvec3(1.0);
    hi = glm::dvec3(0.0);
    for (std::uint32_t code : cells) {
        const glm::dvec3 cell(occupied_cell_position(code));
        lo = glm::min(lo, cell * side);
        hi = glm::max(hi, (cell + 1.0) * side);
    }
    if (cells.empty()) lo = hi = glm::dvec3(0.0);
}

Result<void> validate(const GpuLayout& gpu) {
    auto fail = [](const std::string& what) { return Result<void>(Error{"invalid GPU layout: " + what}); };
    const glm::uvec4 tree = gpu.header.tree, hash = gpu.header.hash;
    if (gpu.entries.size() != L::ENTRY_CELLS)
        return fail("the entry grid is not " + std::to_string(L::ENTRY_CELLS) + " cells");
    if (gpu.nodes.size() >= (1u << (32 - L::ENTRY_NODE_SHIFT)))
        return fail("too many internal nodes for the entry grid");
    for (std::uint32_t entry : gpu.entries) {
        const std::uint32_t kind = L::entry_kind(entry), level = L::entry_level(entry), node = L::entry_node(entry);
        if (level > L::ENTRY_LEVEL) return fail("an entry has an unknown level");
        if (kind == L::KIND_INTERNAL ? (level != L::ENTRY_LEVEL || node >= gpu.nodes.size())
                                     : node >= std::max<std::size_t>(gpu.nodes.size(), 1))
            return fail("an entry names a node out of range");
    }
    if (tree.x > L::KIND_CLEAR) return fail("unknown root kind");
    if (tree.y != gpu.nodes.size() || (tree.x == L::KIND_INTERNAL) != (tree.y > 0))
        return fail("node count does not match the root");
    if (tree.w >= L::MODE_COUNT) return fail("unknown mode");
    if (hash.z > L::GRADIENTS_FP16) return fail("unknown gradient format");
    if (const float max_error = glm::uintBitsToFloat(hash.w); !(std::isfinite(max_error) && max_error > 0.0f))
        return fail("max error not a positive number");
    for (std::size_t i = 0; i < gpu.nodes.size(); ++i) {
        const glm::uvec2 node = gpu.nodes[i];
        if (node.x > 0xFFFFu) return fail("node " + std::to_string(i) + " has unknown child kinds");
        // Every 2-bit child kind is a known one (layout.h).
        std::uint32_t internal = 0;
        for (std::uint32_t c = 0; c < 8; ++c) internal += L::child_kind(node.x, c) == L::KIND_INTERNAL;
        // Children strictly after the parent, so every descent moves forward and ends.
        if (internal && (node.y <= i || std::size_t(node.y) + internal > gpu.nodes.size()))
            return fail("node " + std::to_string(i) + " has children out of order or out of range");
    }
    if (gpu.corner_path == CornerPath::image) {
        // Every leaf's brick is its parent's node index (or 0), in range by the checks above.
        const std::size_t expected = std::max<std::size_t>(gpu.nodes.size(), 1) * L::BRICK_SIDE * L::BRICK_SIDE *
                                     L::BRICK_SIDE * L::brick_corner_halves(tree.w, hash.z);
        if (gpu.brick_count != std::max<std::size_t>(gpu.nodes.size(), 1) || gpu.bricks.size() != expected)
            return fail("the corner bricks do not match the node count");
        return success();
    }
    if (hash.x == 0 || hash.y == 0) return fail("empty corner hash");
    if (gpu.buckets.size() * 2 < hash.x) return fail("bucket buffer shorter than its bucket count");
    const std::uint32_t x2 = words_per_slot_x2(Mode(tree.w), Gradients(hash.z));
    if (gpu.corners.size() * 2 < std::size_t(hash.y) * x2) return fail("corner buffer shorter than its slots");
    return success();
}

void gpu_brick_values(const GpuLayout& gpu, std::uint32_t brick, glm::uvec3 at, float* v) {
    const Mode mode = Mode(gpu.header.tree.w);
    const Gradients gradients = Gradients(gpu.header.hash.z);
    const std::uint32_t halves = L::brick_corner_halves(std::uint32_t(mode), std::uint32_t(gradients));
    const std::size_t texel = std::size_t(brick) * L::BRICK_SIDE * L::BRICK_SIDE * L::BRICK_SIDE + at.x +
                              L::BRICK_SIDE * (at.y + L::BRICK_SIDE * at.z);
    std::uint32_t w[4] = {0, 0, 0, 0};
    for (std::uint32_t h = 0; h < halves; ++h)
        w[h / 2] |= std::uint32_t(gpu.bricks[texel * halves + h]) << (16 * (h & 1u));
    decode_slot(mode, gradients, w, v);
}

VkFormat brick_format(Mode mode, Gradients gradients) {
    switch (L::brick_corner_halves(std::uint32_t(mode), std::uint32_t(gradients))) {
        case 1: return VK_FORMAT_R16_UINT;
        case 2: return VK_FORMAT_R32_UINT;
        case 4: return VK_FORMAT_R32G32_UINT;
        default: return VK_FORMAT_R32G32B32A32_UINT;
    }
}

Result<BrickImageShape> brick_image_shape(std::uint64_t bricks, std::uint32_t max_side) {
    const std::uint64_t texels_x = L::BRICK_SIDE;
    const std::uint64_t most_x = max_side / texels_x, most_yz = max_side / L::BRICK_SIDE;
    auto floor_log2 = [](std::uint64_t v) { return v ? std::uint32_t(63 - std::countl_zero(v)) : 0u; };
    bricks = std::max<std::uint64_t>(bricks, 1);
    if (most_x == 0 || most_yz == 0)
        return Error{"a 3D image side of " + std::to_string(max_side) + " texels holds no corner brick",
                     ErrorKind::limit};
    // About a cube of bricks, its rows powers of two so that the shader finds a brick by shifts:
    // rows no longer than the cube's side, so that the last slice wastes little, longer only
    // where the depth would pass the limit.
    const std::uint64_t side = std::uint64_t(std::ceil(std::cbrt(double(bricks))));
    BrickImageShape shape;
    shape.row_shift_x = std::min(floor_log2(side), floor_log2(most_x));
    shape.row_shift_y = std::min(floor_log2(side), floor_log2(most_yz));
    auto depth = [&] {
        const std::uint64_t per_slice = std::uint64_t(1) << (shape.row_shift_x + shape.row_shift_y);
        return (bricks + per_slice - 1) / per_slice;
    };
    while (depth() > most_yz && (shape.row_shift_x < floor_log2(most_x) || shape.row_shift_y < floor_log2(most_yz))) {
        if (shape.row_shift_x <= shape.row_shift_y && shape.row_shift_x < floor_log2(most_x))
            ++shape.row_shift_x;
        else
            ++shape.row_shift_y;
    }
    const std::uint64_t per_slice = std::uint64_t(1) << (shape.row_shift_x + shape.row_shift_y);
    const std::uint64_t deep = depth();
    if (deep > most_yz)
        return Error{"its " + std::to_string(bricks) + " corner bricks need a 3D image " +
                         std::to_string(deep * L::BRICK_SIDE) + " texels deep (" + std::to_string(per_slice) +
                         " bricks per slice), over the device's maxImageDimension3D of " + std::to_string(max_side) +
                         "; use the hash corner path (--corners hash), a lower max level or a larger max error",
                     ErrorKind::limit};
    shape.extent = glm::uvec3(std::uint32_t(texels_x << shape.row_shift_x),
                              std::uint32_t(L::BRICK_SIDE << shape.row_shift_y), std::uint32_t(deep * L::BRICK_SIDE));
    return shape;
}

GpuLeaf gpu_find_leaf(const GpuLayout& gpu, glm::vec3 local) {
    local = glm::clamp(local, glm::vec3(0.0f), glm::vec3(1.0f));
    const std::uint32_t full = 1u << L::MAX_LEVEL;
    const glm::uvec3 q = glm::min(glm::uvec3(local * float(full)), glm::uvec3(full - 1u));
    const glm::uvec3 e = q >> (L::MAX_LEVEL - L::ENTRY_LEVEL);
    const std::uint32_t entry = gpu.entries[e.x + L::ENTRY_SIDE * (e.y + L::ENTRY_SIDE * e.z)];
    std::uint32_t kind = L::entry_kind(entry), level = L::entry_level(entry), node = L::entry_node(entry);
    std::uint32_t parent = node;
    for (; level < L::MAX_LEVEL && kind == L::KIND_INTERNAL; ++level) {
        parent = node;
        const std::uint32_t shift = L::MAX_LEVEL - 1 - level;
        const std::uint32_t child = ((q.x >> shift) & 1u) | (((q.y >> shift) & 1u) << 1) | (((q.z >> shift) & 1u) << 2);
        const glm::uvec2 n = gpu.nodes[node];
        kind = L::child_kind(n.x, child);
        node = L::internal_child(n.x, n.y, child);
    }
    return GpuLeaf{kind, level, q >> (L::MAX_LEVEL - level), parent};
}

std::uint32_t gpu_corner_slot(const GpuLayout& gpu, glm::uvec3 p) {
    const std::uint32_t bucket = L::reduce_range(L::corner_hash(p.x, p.y, p.z, 0u), gpu.header.hash.x);
    const std::uint32_t seed = L::bucket_seed(gpu.buckets[bucket >> 1], bucket);
    return L::reduce_range(L::corner_hash(p.x, p.y, p.z, seed + 1u), gpu.header.hash.y);
}

void decode_slot(Mode mode, Gradients gradients, const std::uint32_t* w, float* v) {
    auto half = [](std::uint32_t word, int which) { return glm::unpackHalf1x16(std::uint16_t(word >> (16 * which))); };
    if (mode == Mode::trilinear) {
        v[0] = half(w[0], 0);
        return;
    }
    if (gradients == Gradients::fp16) {
        v[0] = half(w[0], 0), v[1] = half(w[0], 1), v[2] = half(w[1], 0), v[3] = half(w[1], 1);
        w += 2;
    } else {
        v[0] = half(w[0], 0);
        const glm::vec3 g = decode_octahedral(w[0] >> 16);
        v[1] = g.x, v[2] = g.y, v[3] = g.z;
        w += 1;
    }
    if (mode == Mode::tricubic) v[4] = half(w[0], 0), v[5] = half(w[0], 1), v[6] = half(w[1], 0), v[7] = half(w[1], 1);
}

void gpu_corner_values(const GpuLayout& gpu, std::uint32_t s, float* v) {
    const Mode mode = Mode(gpu.header.tree.w);
    const Gradients gradients = Gradients(gpu.header.hash.z);
    if (mode == Mode::trilinear) {
        const std::uint32_t word = gpu.corners[s / 2] >> (16 * (s & 1u));
        decode_slot(mode, gradients, &word, v);
        return;
    }
    decode_slot(mode, gradients, &gpu.corners[std::size_t(s) * words_per_slot_x2(mode, gradients) / 2], v);
}

}  // namespace vkadf
