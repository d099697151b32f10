// Top-down, error-bounded ADF builder.
//
// The octree is built one level at a time. Every position the builder ever evaluates (cell
// corners and error-test points) lies on one integer grid two levels finer than the deepest
// cell, so the exact distance at a position is computed once, in parallel, and shared by every
// cell that touches it; corner samples are shared the same way. For each cell at a level:
//   1. corners and centre are evaluated exactly;
//   2. a cell that cannot hold the surface (|d(centre)| > half its diagonal + max error) stays
//      a leaf in a surface ADF and is marked empty, so the tracer can skip it;
//   3. otherwise the reconstruction from the corner samples, exactly as the GPU sees them
//      (quantized: layout.h, "Corner samples"), is compared with the exact distance at the
//      error-test points, and
//      the cell is split while the error exceeds max_error and the level is below max_level.
// Levels are emitted in breadth-first order, so the 8 children of a cell are contiguous and
// come after it, as shaders/layout.h requires.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <string>
#include <tuple>
#include <vector>

#include <glm/gtc/bitfield.hpp>
#include <glm/gtc/packing.hpp>

#include "format/gpu_layout.h"
#include "shaders/layout.h"
#include "util/key_table.h"
#include "util/parallel.h"
#include "vkadf/adf.h"
#include "vkadf/build.h"
#include "vkadf/reconstruct.h"

#include <unistd.h>

namespace vkadf {
namespace {

namespace L = layout;

using Key = std::uint64_t;
constexpr int kKeyBits = 21;
constexpr double kStrictMargin = 0.75;  // per axis: enough for a grid of 2^(12 + 2) + 1 points

Key make_key(const glm::ivec3& p) { return Key(p.x) | (Key(p.y) << kKeyBits) | (Key(p.z) << (2 * kKeyBits)); }

// Every third bit of x, packed (the inverse of the spreading in glm::bitfieldInterleave,
// which glm does not provide).
std::uint64_t compact_bits(std::uint64_t x) {
    x &= 0x1249249249249249ull;
    x = (x | x >> 2) & 0x10c30c30c30c30c3ull;
    x = (x | x >> 4) & 0x100f00f00f00f00full;
    x = (x | x >> 8) & 0x1f0000ff0000ffull;
    x = (x | x >> 16) & 0x1f00000000ffffull;
    x = (x | x >> 32) & 0x1fffff;
    return x;
}

// A key's position along the Morton curve (x, y, z interleaved bit by bit), and back.
std::uint64_t to_morton(Key key) {
    const Key mask = (Key(1) << kKeyBits) - 1;
    return glm::bitfieldInterleave(std::uint32_t(key & mask), std::uint32_t((key >> kKeyBits) & mask),
                                   std::uint32_t(key >> (2 * kKeyBits)));
}
Key from_morton(std::uint64_t code) {
    return Key(compact_bits(code)) | Key(compact_bits(code >> 1)) << kKeyBits |
           Key(compact_bits(code >> 2)) << (2 * kKeyBits);
}

struct Exact {
    float distance;  // root units
    glm::vec3 gradient;
};

// The error-test points of a cell in quarters of its side: Frisken's 19 (centre, 6 face
// centres, 12 edge midpoints: every point of {0, 2, 4}^3 that is not a corner) plus the 8
// points at (1/4, 3/4)^3. All lie on the grid two levels below the cell.
std::vector<glm::ivec3> make_test_points(bool strict) {
    std::vector<glm::ivec3> points;
    if (strict) {
        // Every point of the 5x5x5 grid but the corners: 117 points, at a quarter of the
        // cell's side from each other.
        for (int z = 0; z <= 4; ++z)
            for (int y = 0; y <= 4; ++y)
                for (int x = 0; x <= 4; ++x)
                    if (!((x == 0 || x == 4) && (y == 0 || y == 4) && (z == 0 || z == 4))) points.emplace_back(x, y, z);
        return points;
    }
    for (int z = 0; z <= 4; z += 2)
        for (int y = 0; y <= 4; y += 2)
            for (int x = 0; x <= 4; x += 2)
                if (!((x == 0 || x == 4) && (y == 0 || y == 4) && (z == 0 || z == 4))) points.emplace_back(x, y, z);
    for (int z = 1; z <= 3; z += 2)
        for (int y = 1; y <= 3; y += 2)
            for (int x = 1; x <= 3; x += 2) points.emplace_back(x, y, z);
    return points;
}

// The order in which the error test visits the points: farthest from the nearest corner first,
// where the reconstruction strays most, so that a cell that must split (most cells near the
// surface) fails after one or two points instead of many. The test stops at the first failure
// and its answer, any point over the bound, does not depend on the order.
void order_test_points(std::vector<glm::ivec3>& points) {
    auto corner_distance2 = [](const glm::ivec3& t) {
        const glm::ivec3 d = glm::min(t, 4 - t);
        return d.x * d.x + d.y * d.y + d.z * d.z;
    };
    // std::sort with a full tie-break, not std::stable_sort: libstdc++ 12 frees stable_sort's
    // temporary buffer with free() after operator new, which AddressSanitizer reports.
    std::sort(points.begin(), points.end(), [&](const glm::ivec3& a, const glm::ivec3& b) {
        const int da = corner_distance2(a), db = corner_distance2(b);
        if (da != db) return da > db;
        return std::tie(a.z, a.y, a.x) < std::tie(b.z, b.y, b.x);
    });
}

// std::sort on all threads: the parts are sorted at once, then merged pairwise. Keys that compare
// equal are equal, so the result is std::sort's. The merges go through a scratch copy, not
// std::inplace_merge, whose temporary buffer trips AddressSanitizer with libstdc++ 12 (as
// std::stable_sort's does).
void parallel_sort(std::vector<std::uint64_t>& v) {
    const std::size_t parts = std::min<std::size_t>(hardware_threads(), std::max<std::size_t>(1, v.size() >> 16));
    std::vector<std::size_t> bound(parts + 1);
    for (std::size_t p = 0; p <= parts; ++p) bound[p] = v.size() * p / parts;
    parallel_for(parts, 1, [&](std::size_t begin, std::size_t end) {
        for (std::size_t p = begin; p < end; ++p) std::sort(v.begin() + bound[p], v.begin() + bound[p + 1]);
    });
    std::vector<std::uint64_t> scratch(parts > 1 ? v.size() : 0);
    for (std::size_t width = 1; width < parts; width *= 2) {
        const std::size_t pairs = (parts + 2 * width - 1) / (2 * width);
        parallel_for(pairs, 1, [&](std::size_t begin, std::size_t end) {
            for (std::size_t k = begin; k < end; ++k) {
                const std::size_t first = 2 * width * k, middle = std::min(first + width, parts),
                                  last = std::min(first + 2 * width, parts);
                if (middle >= last) continue;
                const auto a = v.begin() + bound[first], m = v.begin() + bound[middle], b = v.begin() + bound[last];
                std::merge(a, m, m, b, scratch.begin() + bound[first]);
                std::copy(scratch.begin() + bound[first], scratch.begin() + bound[last], a);
            }
        });
    }
}

std::size_t physical_memory() {
    const long pages = sysconf(_SC_PHYS_PAGES), page = sysconf(_SC_PAGE_SIZE);
    return pages > 0 && page > 0 ? std::size_t(pages) * std::size_t(page) : std::size_t(8) << 30;
}

class Builder {
public:
    Builder(const DistanceOracle& oracle, const BuildParams& params)
        : oracle_(oracle), params_(params), test_points_(make_test_points(params.strict)) {
        order_test_points(test_points_);
        const Mesh& mesh = oracle.mesh();
        adf_.mode = params.mode;
        adf_.gradients = params.gradients;
        adf_.max_level = std::uint32_t(params.max_level);
        adf_.max_error = params.max_error;
        adf_.surface = params.surface;
        adf_.bbox_min = mesh.bbox_min;
        adf_.bbox_max = mesh.bbox_max;
        if (params.root_size > 0.0) {
            adf_.root_min = params.root_min;
            adf_.root_size = params.root_size;
        } else {
            root_cube(mesh.bbox_min, mesh.bbox_max, adf_.root_min, adf_.root_size);
        }
        grid_levels_ = params.max_level + 2;
        grid_scale_ = 1.0 / double(1 << grid_levels_);
        memory_budget_ = params.max_memory_bytes ? params.max_memory_bytes : physical_memory() / 2;
    }

    Result<Adf> run(BuildStats* stats_out) {
        const auto start = std::chrono::steady_clock::now();
        BuildStats stats;
        std::vector<glm::ivec3> cells{glm::ivec3(0)};  // origins on the fine grid
        for (int level = 0; !cells.empty(); ++level) {
            if (Result<void> s = check_memory(cells.size(), level); !s) return s.error();
            const int side = 1 << (grid_levels_ - level);  // cell side in grid steps
            LevelStats level_stats;
            level_stats.cells = cells.size();

            // 1. Corners and centres, exactly.
            std::vector<Key> keys;
            keys.reserve(cells.size() * 9);
            for (const glm::ivec3& o : cells) {
                for (int c = 0; c < 8; ++c)
                    keys.push_back(make_key(o + side * glm::ivec3(c & 1, (c >> 1) & 1, c >> 2)));
                keys.push_back(make_key(o + glm::ivec3(side / 2)));
            }
            const std::vector<std::uint32_t> known = evaluate(keys, false);  // of keys[i] at i, in exact_
            // In cell order, on one thread: corner numbers are given out in order of first use.
            std::vector<std::uint32_t> corners(cells.size() * 8);
            for (std::size_t i = 0; i < cells.size(); ++i)
                for (int c = 0; c < 8; ++c) corners[8 * i + c] = corner_index(known[9 * i + c], keys[9 * i + c]);
            fill_mixed_partials(level);

            // 2. Which cells may hold the surface, and which need their error tested.
            const float h = float(side * grid_scale_);  // root units
            const float half_diagonal = 0.5f * std::sqrt(3.0f) * h;
            const float max_error = float(params_.max_error);
            // Strict builds test against a tighter bound: between test points the error grows
            // (DESIGN.md), and this margin keeps the promise there (measured: README).
            const float test_error = params_.strict ? float(params_.max_error * kStrictMargin) : max_error;
            std::vector<std::uint8_t> near_surface(cells.size()), test(cells.size());
            for (std::size_t i = 0; i < cells.size(); ++i) {
                const float d = exact_[known[9 * i + 8]].distance;
                near_surface[i] = std::fabs(d) <= half_diagonal + max_error;
                test[i] = level < params_.max_level && (near_surface[i] || !params_.surface);
            }

            // 3. Error test: exact distance at the test points against the reconstruction.
            keys.clear();
            std::vector<std::size_t> first_test(cells.size());  // cell i's test points: keys[first_test[i]...]
            for (std::size_t i = 0; i < cells.size(); ++i) {
                first_test[i] = keys.size();
                if (test[i])
                    for (const glm::ivec3& t : test_points_) keys.push_back(make_key(cells[i] + t * (side / 4)));
            }
            // The new points' signs are carried from the cells' corners and centres where the
            // oracle allows it (carry_signs), and evaluated directly elsewhere.
            const std::vector<std::uint32_t> exact = evaluate(keys, oracle_.carries_signs());
            if (pending_count_ > 0) carry_signs(cells, test, first_test, known, exact, side);
            std::vector<std::uint8_t> split(cells.size(), 0);
            parallel_for(cells.size(), 256, [&](std::size_t begin, std::size_t end) {
                for (std::size_t i = begin; i < end; ++i) {
                    if (!test[i]) continue;
                    const CellSamples samples = cell_samples(adf_.mode, adf_.corner_values.data(), &corners[8 * i]);
                    for (std::size_t j = 0; j < test_points_.size(); ++j) {
                        const glm::ivec3& t = test_points_[j];
                        const float distance = exact_[exact[first_test[i] + j]].distance;
                        const float value = reconstruct_value(adf_.mode, samples, glm::vec3(t) * 0.25f, h);
                        if (!(std::fabs(value - distance) <= test_error)) {
                            split[i] = 1;
                            break;
                        }
                    }
                }
            });

            // 4. Emit this level's nodes; children go to the next level in order.
            std::vector<glm::ivec3> next;
            const std::size_t next_base = adf_.nodes.size() + cells.size();
            for (std::size_t i = 0; i < cells.size(); ++i) {
                level_stats.tested += test[i];
                if (split[i]) {
                    adf_.nodes.push_back(L::file_node(L::FILE_NODE_INTERNAL, std::uint32_t(next_base + next.size())));
                    for (int c = 0; c < 8; ++c)
                        next.push_back(cells[i] + (side / 2) * glm::ivec3(c & 1, (c >> 1) & 1, c >> 2));
                    continue;
                }
                const std::uint32_t type = near_surface[i] ? L::FILE_NODE_SURFACE : L::FILE_NODE_EMPTY;
                adf_.nodes.push_back(L::file_node(type, std::uint32_t(adf_.leaf_count())));
                adf_.leaf_corners.insert(adf_.leaf_corners.end(), &corners[8 * i], &corners[8 * i + 8]);
                ++level_stats.leaves;
                stats.surface_leaves += near_surface[i];
            }
            stats.levels.push_back(level_stats);
            stats.cells += cells.size();
            cells = std::move(next);
            if (params_.progress) {
                BuildProgress progress;
                progress.level = level;
                progress.cells_at_level = level_stats.cells;
                progress.cells_so_far = stats.cells;
                progress.seconds = seconds_since(start);
                params_.progress(progress);
            }
        }
        stats.leaves = adf_.leaf_count();
        stats.corners = adf_.corner_count();
        stats.distance_queries = queries_;
        stats.bytes = gpu_bytes(adf_);
        stats.seconds = seconds_since(start);
        stats.sign = oracle_.sign_method();
        stats.sign_reason = oracle_.sign_reason();
        stats.signs_carried = carried_;
        if (stats_out) *stats_out = stats;
        if (Result<void> valid = validate(adf_); !valid) return valid.error();  // a builder bug, not bad input
        return std::move(adf_);
    }

private:
    static double seconds_since(std::chrono::steady_clock::time_point start) {
        return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    }

    glm::dvec3 world(Key key) const {
        const glm::dvec3 grid(double(key & ((Key(1) << kKeyBits) - 1)),
                              double((key >> kKeyBits) & ((Key(1) << kKeyBits) - 1)), double(key >> (2 * kKeyBits)));
        return adf_.root_min + grid * (grid_scale_ * adf_.root_size);
    }

    // Exact distance at every key not yet known, on all threads; returns where each key's
    // value is in exact_. defer_signs: the new values are unsigned, exact_[pending_base_, +
    // pending_count_), until carry_signs() signs them.
    std::vector<std::uint32_t> evaluate(const std::vector<Key>& keys, bool defer_signs) {
        std::vector<std::uint32_t> index(keys.size());
        parallel_for(keys.size(), 4096, [&](std::size_t begin, std::size_t end) {
            for (std::size_t i = begin; i < end; ++i) index[i] = known_.find(keys[i]);
        });
        std::vector<Key> missing;
        for (std::size_t i = 0; i < keys.size(); ++i)
            if (index[i] == KeyTable::kNone) missing.push_back(to_morton(keys[i]));
        // In Morton (Z) order: the parallel loop hands out runs of consecutive points, and a
        // run that is a compact 3D block, not a stretch of a z slice, walks the same parts of
        // the winding-number tree (which the oracle walks once for a batch of such points:
        // WindingNumber::inside_many) and of Embree's BVH point after point, so they stay in cache.
        // Each result depends on its point alone (the oracle's bounded searches give query()'s
        // bits), so the order changes no result.
        parallel_sort(missing);
        missing.erase(std::unique(missing.begin(), missing.end()), missing.end());
        if (missing.empty()) return index;
        // Grown now, while the query buffers below do not exist yet: the peak stays lower.
        known_.reserve(known_.size() + missing.size());
        const std::size_t base = exact_.size();
        exact_.resize(base + missing.size());
        corner_of_.resize(base + missing.size(), kNoCorner);
        std::vector<glm::dvec3> points(missing.size());
        parallel_for(missing.size(), 4096, [&](std::size_t begin, std::size_t end) {
            for (std::size_t i = begin; i < end; ++i) {
                missing[i] = from_morton(missing[i]);
                points[i] = world(missing[i]);
            }
        });
        std::vector<DistanceSample> samples(points.size());
        if (defer_signs) {
            oracle_.query_many_unsigned(points, samples);
        } else {
            oracle_.query_many(points, samples);
            if (oracle_.carries_signs()) {
                // Signed directly: their margins, for the points that inherit their signs.
                std::vector<std::uint8_t> inside(points.size());
                std::vector<float> margin(points.size());
                oracle_.sign_many(points, inside, margin);
                margins_.resize(base + missing.size());
                std::copy(margin.begin(), margin.end(), margins_.begin() + std::ptrdiff_t(base));
            }
        }
        queries_ += points.size();
        points = {};
        const double inv_root = 1.0 / adf_.root_size;
        parallel_for(missing.size(), 4096, [&](std::size_t begin, std::size_t end) {
            for (std::size_t i = begin; i < end; ++i)
                exact_[base + i] = Exact{float(samples[i].distance * inv_root), glm::vec3(samples[i].gradient)};
        });
        if (defer_signs) {
            pending_base_ = base;
            pending_count_ = missing.size();
            pending_keys_ = missing;
            on_surface_.resize(missing.size());
            for (std::size_t i = 0; i < missing.size(); ++i) on_surface_[i] = samples[i].distance == 0.0;
        }
        samples = {};
        known_.insert_all(missing, std::uint32_t(base));
        parallel_for(keys.size(), 4096, [&](std::size_t begin, std::size_t end) {
            for (std::size_t i = begin; i < end; ++i)
                if (index[i] == KeyTable::kNone) index[i] = known_.find(keys[i]);
        });
        return index;
    }

    // Signs for the unsigned points of this level's error test, exact_[pending_base_, +
    // pending_count_). Each is carried from a point of a cell that tests it (its owner, the
    // first such cell), along the segment between them, where
    //   - the balls of radius |d| around both ends cover the segment, so it meets no triangle,
    //   - and w cannot drift across 1/2 on the way: |grad w| <= G over the cell's ball
    //     (sign_gradient_bound; 0 on closed meshes), and the known point's margin (how far its
    //     w is from the decision, DistanceOracle::sign_many) exceeds G x the segment's length;
    //     the carried point keeps what is left of it.
    // First from the cell's corners and centre, then from its test points signed so; the rest
    // are evaluated directly, in one batch in Morton order.
    void carry_signs(const std::vector<glm::ivec3>& cells, const std::vector<std::uint8_t>& test,
                     const std::vector<std::size_t>& first_test, const std::vector<std::uint32_t>& known,
                     const std::vector<std::uint32_t>& exact, int side) {
        const std::size_t base = pending_base_, n = pending_count_;
        constexpr std::uint32_t kNoOwner = ~std::uint32_t(0);
        std::vector<std::uint32_t> owner(n, kNoOwner);
        for (std::size_t i = 0; i < cells.size(); ++i) {
            if (!test[i]) continue;
            for (std::size_t j = 0; j < test_points_.size(); ++j) {
                const std::uint32_t e = exact[first_test[i] + j];
                if (e >= base && owner[e - base] == kNoOwner) owner[e - base] = std::uint32_t(i);
            }
        }
        margins_.resize(base + n, 0.0f);
        // state: 0 unsigned, 1 inside, 2 outside; rounds read only what earlier rounds wrote.
        std::vector<std::uint8_t> state(n, 0), next(n, 0);
        std::vector<float> margin(n, 0.0f);
        const double step = grid_scale_;  // root units per grid step
        const double root = adf_.root_size;
        const double h = side * step;
        const int quarter = side / 4;
        const float slack = 1.0f - 1e-5f;  // the float distances' rounding, with room to spare
        std::vector<double> gradient_bound(cells.size(), 0.0);
        for (int round = 0; round < 2; ++round) {
            parallel_for(cells.size(), 64, [&](std::size_t begin, std::size_t end) {
                std::uint32_t from[64];
                glm::ivec3 at[64];
                for (std::size_t i = begin; i < end; ++i) {
                    if (!test[i]) continue;
                    // Candidates: corners and centre (signed at an earlier level), and in the
                    // second round the cell's test points the first round signed.
                    int count = 0;
                    for (int c = 0; c < 8; ++c) {
                        from[count] = known[9 * i + c];
                        at[count++] = cells[i] + side * glm::ivec3(c & 1, (c >> 1) & 1, c >> 2);
                    }
                    from[count] = known[9 * i + 8];
                    at[count++] = cells[i] + glm::ivec3(side / 2);
                    if (round == 1)
                        for (std::size_t j = 0; j < test_points_.size() && count < 64; ++j) {
                            const std::uint32_t e = exact[first_test[i] + j];
                            if (e >= base && state[e - base] != 0) {
                                from[count] = e;
                                at[count++] = cells[i] + test_points_[j] * quarter;
                            }
                        }
                    if (round == 0) {
                        const glm::dvec3 centre = adf_.root_min + (glm::dvec3(cells[i]) + 0.5 * side) * (step * root);
                        const double radius = 0.5 * std::sqrt(3.0) * h * root;
                        gradient_bound[i] = oracle_.sign_gradient_bound(centre, radius, 1.0 / (0.25 * h * root));
                    }
                    const double g = gradient_bound[i] * root;  // per root unit
                    // No candidate lies closer than a quarter side, and no margin exceeds 1/2:
                    // nothing can be carried in this cell (most cells of a mesh full of open
                    // edges), or nothing new in the second round.
                    if (g * 0.25 * h >= 0.5 || (round == 1 && count == 9)) continue;
                    for (std::size_t j = 0; j < test_points_.size(); ++j) {
                        const std::uint32_t e = exact[first_test[i] + j];
                        if (e < base || owner[e - base] != i || state[e - base] != 0) continue;
                        const glm::ivec3 q = cells[i] + test_points_[j] * quarter;
                        const float dq = exact_[e].distance;  // unsigned
                        float best = 0.0f;
                        std::uint8_t sign = 0;
                        for (int k = 0; k < count; ++k) {
                            const std::uint32_t p = from[k];
                            const bool pending = p >= base;
                            const float dp = exact_[p].distance;
                            if (!pending && dp == 0.0f) continue;  // on the surface: no side
                            const double length = glm::length(glm::dvec3(q - at[k])) * step;
                            if (!(double(std::abs(dp) + dq) * slack > length)) continue;
                            const float left = float((pending ? margin[p - base] : margins_[p]) - g * length);
                            if (!(left > best) && sign != 0) continue;
                            if (!(left > 0.0f)) continue;
                            best = left;
                            sign = pending ? state[p - base] : (dp < 0.0f ? 1 : 2);
                        }
                        if (sign != 0) {
                            next[e - base] = sign;
                            margin[e - base] = best;
                        }
                    }
                }
            });
            for (std::size_t k = 0; k < n; ++k)
                if (state[k] == 0 && next[k] != 0) state[k] = next[k];
        }
        // The rest, directly.
        std::vector<std::size_t> direct;
        for (std::size_t k = 0; k < n; ++k)
            if (state[k] == 0) direct.push_back(k);
        carried_ += n - direct.size();
        std::vector<glm::dvec3> points(direct.size());
        parallel_for(direct.size(), 4096, [&](std::size_t begin, std::size_t end) {
            for (std::size_t k = begin; k < end; ++k) points[k] = world(pending_keys_[direct[k]]);
        });
        std::vector<std::uint8_t> inside(direct.size());
        std::vector<float> direct_margin(direct.size());
        oracle_.sign_many(points, inside, direct_margin);
        for (std::size_t k = 0; k < direct.size(); ++k) {
            state[direct[k]] = inside[k] ? 1 : 2;
            margin[direct[k]] = direct_margin[k];
        }
        parallel_for(n, 4096, [&](std::size_t begin, std::size_t end) {
            for (std::size_t k = begin; k < end; ++k) {
                margins_[base + k] = margin[k];
                if (state[k] != 1) continue;
                // What the oracle's signed query gives: the distance negated, and the gradient
                // too unless the point lies on the surface (where it is the face normal).
                Exact& x = exact_[base + k];
                x.distance = -x.distance;
                if (!on_surface_[k]) x.gradient = -x.gradient;
            }
        });
        pending_count_ = 0;
    }

    // The corner sample of the point whose exact value is exact_[e], created on first use.
    std::uint32_t corner_index(std::uint32_t e, Key key) {
        if (corner_of_[e] != kNoCorner) return corner_of_[e];
        const std::uint32_t corner = corner_of_[e] = std::uint32_t(adf_.corner_count());
        const Exact& x = exact_[e];
        // Quantized as the GPU stores it (format/gpu_layout.h), so the error test sees what the
        // tracer will.
        float v[8] = {x.distance, x.gradient.x, x.gradient.y, x.gradient.z, 0.0f, 0.0f, 0.0f, 0.0f};
        quantize_corner(adf_.mode, adf_.gradients, v);
        adf_.corner_values.insert(adf_.corner_values.end(), v, v + values_per_corner(adf_.mode));
        // Tricubic: the mixed partials are filled in parallel for the whole level by
        // fill_mixed_partials().
        if (adf_.mode == Mode::tricubic) pending_partials_.push_back({corner, key});
        return corner;
    }

    // Tricubic: the mixed partials of the corners created at this level, on all threads.
    void fill_mixed_partials(int level) {
        parallel_for(pending_partials_.size(), 64, [&](std::size_t begin, std::size_t end) {
            for (std::size_t i = begin; i < end; ++i) {
                const MixedPartials m = mixed_partials(world(pending_partials_[i].key), level);
                float* v = &adf_.corner_values[std::size_t(pending_partials_[i].corner) * 8 + 4];
                v[0] = round_to_fp16(m.fxy);
                v[1] = round_to_fp16(m.fxz);
                v[2] = round_to_fp16(m.fyz);
                v[3] = round_to_fp16(m.fxyz);
            }
        });
        queries_ += 10 * pending_partials_.size();
        pending_partials_.clear();
    }

    struct MixedPartials {
        float fxy, fxz, fyz, fxyz;
    };
    // Tricubic's mixed partials by central differences of the exact gradient, with a step of a
    // quarter of the side of the first (coarsest) cell that uses the corner: a tiny step
    // straddles gradient kinks and gives huge values in cells never tested (DESIGN.md).
    MixedPartials mixed_partials(const glm::dvec3& p, int level) const {
        const double delta = 0.25 * adf_.root_size / double(1 << level);
        std::vector<glm::dvec3> points;
        for (int a = 0; a < 3; ++a)
            for (int s : {1, -1}) {
                glm::dvec3 q = p;
                q[a] += s * delta;
                points.push_back(q);
            }
        for (int sy : {1, -1})
            for (int sz : {1, -1}) points.push_back(p + glm::dvec3(0.0, sy * delta, sz * delta));
        std::vector<DistanceSample> g(points.size());
        for (std::size_t i = 0; i < points.size(); ++i) g[i] = oracle_.query(points[i]);
        // g[0], g[1]: +-x; g[2], g[3]: +-y; g[4], g[5]: +-z; g[6..9]: (+y+z, +y-z, -y+z, -y-z)
        const double inv = 1.0 / (2.0 * delta);
        const double fxy = 0.5 * ((g[2].gradient.x - g[3].gradient.x) + (g[0].gradient.y - g[1].gradient.y)) * inv;
        const double fxz = 0.5 * ((g[4].gradient.x - g[5].gradient.x) + (g[0].gradient.z - g[1].gradient.z)) * inv;
        const double fyz = 0.5 * ((g[4].gradient.y - g[5].gradient.y) + (g[2].gradient.z - g[3].gradient.z)) * inv;
        const double fxyz = (g[6].gradient.x - g[7].gradient.x - g[8].gradient.x + g[9].gradient.x) * inv * inv;
        // In root units the second derivatives scale by the root side (adf.h).
        const double r = adf_.root_size;
        return {float(fxy * r), float(fxz * r), float(fyz * r), float(fxyz * r * r)};
    }

    Result<void> check_memory(std::size_t cells, int level) const {
        // Every evaluated point costs its slot in known_ (16 bytes, the table at most 2/3 full
        // and grown by doubling: up to 48 bytes a key), its Exact and its corner_of_ entry. Per
        // cell at most 8 corners and the test points are new, plus node, leaf and corner storage.
        constexpr std::size_t per_point = 48 + sizeof(Exact) + sizeof(std::uint32_t);
        const std::size_t per_cell =
            (test_points_.size() + 8) * per_point + 4 + 32 + 8 * values_per_corner(adf_.mode) * 4;
        const std::size_t estimate =
            known_.size() * per_point + adf_.corner_values.size() * 4 + adf_.leaf_corners.size() * 4 + cells * per_cell;
        if (estimate <= memory_budget_) return success();
        return Error{"the build would need about " + std::to_string(estimate >> 20) + " MiB at level " +
                     std::to_string(level) + " (" + std::to_string(cells) + " cells), over the memory budget of " +
                     std::to_string(memory_budget_ >> 20) +
                     " MiB: lower --max-level, raise --max-error, use a surface ADF, or raise --max-memory"};
    }

    const DistanceOracle& oracle_;
    BuildParams params_;
    std::vector<glm::ivec3> test_points_;
    Adf adf_;
    int grid_levels_ = 0;
    double grid_scale_ = 1.0;
    std::size_t memory_budget_ = 0;
    std::size_t queries_ = 0;
    KeyTable known_;  // every evaluated key -> its index in exact_
    std::vector<Exact> exact_;
    // With an oracle that carries signs: of exact_[i], how far its winding number is known to
    // lie from the decision (DistanceOracle::sign_many); and the unsigned entries of a level.
    std::vector<float> margins_;
    std::size_t pending_base_ = 0, pending_count_ = 0;
    std::vector<Key> pending_keys_;
    std::vector<std::uint8_t> on_surface_;
    std::size_t carried_ = 0;
    static constexpr std::uint32_t kNoCorner = ~std::uint32_t(0);
    std::vector<std::uint32_t> corner_of_;  // of exact_[i]: its corner sample, or kNoCorner
    struct PendingCorner {
        std::uint32_t corner;
        Key key;
    };
    std::vector<PendingCorner> pending_partials_;
};

}  // namespace

Result<void> validate(const BuildParams& params) {
    if (!is_known_mode(std::uint32_t(params.mode))) return Error{"unknown reconstruction mode"};
    if (params.gradients != Gradients::oct16 && params.gradients != Gradients::fp16)
        return Error{"unknown gradient format"};
    if (params.max_level < kMinLevel || params.max_level > kMaxLevel)
        return Error{"max level " + std::to_string(params.max_level) + " is out of range: use " +
                     std::to_string(kMinLevel) + ".." + std::to_string(kMaxLevel) + " (8 is a good start)"};
    if (!std::isfinite(params.max_error) || !(params.max_error > 0.0) || params.max_error >= 1.0)
        return Error{"max error must be a number in (0, 1), relative to the root cube's side (1e-3 is a good start)"};
    const bool root_finite = std::isfinite(params.root_size) && std::isfinite(params.root_min.x) &&
                             std::isfinite(params.root_min.y) && std::isfinite(params.root_min.z);
    if (!root_finite || params.root_size < 0.0)
        return Error{"the root cube must be finite, of side 0 (the mesh's own) or more"};
    return success();
}

Result<Adf> build_adf(const DistanceOracle& oracle, const BuildParams& params, BuildStats* stats) {
    if (Result<void> valid = validate(params); !valid) return valid.error();
    if (params.root_size > 0.0) {
        const Mesh& mesh = oracle.mesh();
        const glm::dvec3 lo = params.root_min, hi = params.root_min + glm::dvec3(params.root_size);
        for (int a = 0; a < 3; ++a)
            if (!(lo[a] <= double(mesh.bbox_min[a]) && double(mesh.bbox_max[a]) <= hi[a]))
                return Error{"the root cube given does not contain the mesh's bounding box",
                             ErrorKind::invalid_argument};
    }
    Builder builder(oracle, params);
    return builder.run(stats);
}

}  // namespace vkadf
