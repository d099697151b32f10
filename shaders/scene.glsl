// The scene as the shaders read it, beyond one ADF: instance records and the BVH of their bounds
// (layout.h, "Scenes"), values at any point of an instance, and the effects that distance fields
// give cheaply (soft shadows, ambient occlusion) traced through one instance and across the
// others. Included by the tracer and by every pass that lights or queries the scene.
#ifndef VKADF_SCENE_GLSL
#define VKADF_SCENE_GLSL

#include "reconstruct.glsl"

layout(set = 0, binding = BINDING_INSTANCES) uniform usamplerBuffer instance_texels;
layout(set = 0, binding = BINDING_BVH) uniform usamplerBuffer bvh_texels;

// The number of instances in the records and the BVH; the pass sets it before walking them.
uint scene_instances = 0u;

// Where the ray leaves the leaf's cube.
float cell_exit(Leaf leaf, vec3 o, vec3 inv) {
    vec3 cell_min = leaf.origin * leaf.size;
    vec3 ca = (cell_min - o) * inv, cb = (cell_min + vec3(leaf.size) - o) * inv;
    vec3 cf = max(ca, cb);
    return min(min(cf.x, cf.y), cf.z);
}

// The leaf at o + t d, where t lies just past `leaf`'s exit (cell_exit plus a nudge). Where the
// ray meets a face at a grazing angle, rounding can lose the nudge, so that the point falls back
// inside `leaf`, or put the exit computed for the leaf the ray is in behind the point itself
// (`behind`): the walk would then find the same leaves again and again without moving on.
// Only then is the point moved across the exit face, half a finest cell beyond it, so that
// every other walk stays exactly as it was.
Leaf next_leaf(Leaf leaf, vec3 o, vec3 d, vec3 inv, float t, bool behind) {
    vec3 p = o + t * d;
    // find_leaf(p) gives this leaf again exactly where p's grid cell at the leaf's level is the
    // leaf's. Tested without a descent, and with one find_leaf() for both cases: lavapipe runs
    // both sides of a branch its 8 lanes take differently, so a second descent would cost
    // every crossing.
    if (behind || leaf_grid_cell(p, leaf.level) == leaf.cell) {
        const float finest_half = 0.5 / float(1u << MAX_LEVEL);
        vec3 cell_min = leaf.origin * leaf.size;
        vec3 ca = (cell_min - o) * inv, cb = (cell_min + vec3(leaf.size) - o) * inv;
        vec3 cf = max(ca, cb);
        vec3 beyond = mix(cell_min - finest_half, cell_min + vec3(leaf.size) + finest_half, greaterThan(d, vec3(0.0)));
        if (cf.x <= cf.y && cf.x <= cf.z) p.x = beyond.x;
        else if (cf.y <= cf.z) p.y = beyond.y;
        else p.z = beyond.z;
    }
    return find_leaf(p);
}

// The reconstruction's value at a point (root units), with a full descent.
// Outside the root cube it goes on as the value at the nearest boundary point plus the way there
// (exact straight out from the boundary, where occlusion samples near it go).
float field_value(vec3 local) {
    vec3 inside = clamp(local, vec3(0.0), vec3(1.0));
    Leaf leaf = find_leaf(inside);
    return cell_value(value_cell(load_cell(leaf), leaf.size), cell_uvw(leaf, inside)) + length(local - inside);
}

// Soft shadow towards `l` (Quilez's penumbra estimate, sharpness k: min of k f / t): sphere-traces
// the ADF from p (root units; outside the root cube too, from where the ray enters it), empty
// leaves crossed whole; 0 when something blocks the light, up to 1 when nothing comes near.
float soft_shadow(vec3 p, vec3 l, float start, float k) {
    vec3 inv = safe_inverse(l);
    vec3 ta = (vec3(0.0) - p) * inv, tb = (vec3(1.0) - p) * inv;
    vec3 tn = min(ta, tb), tf = max(ta, tb);
    float t_leave = min(min(tf.x, tf.y), tf.z);
    float t = max(start, max(max(tn.x, tn.y), tn.z)), result = 1.0;
    // The leaf and its corners are kept while the steps stay inside it, as in trace().
    Leaf leaf = find_leaf(p + t * l);
    float t_exit = cell_exit(leaf, p, inv);
    bool loaded = false, behind = false;
    ValueCell cell;
    for (int i = 0; i < 64 && t < t_leave; ++i) {
        vec3 q = p + t * l;
        if (t >= t_exit) {
            leaf = next_leaf(leaf, p, l, inv, t, behind);
            t_exit = cell_exit(leaf, p, inv);
            loaded = false;
        }
        if (leaf.type == KIND_EMPTY) {
            behind = t_exit < t;  // only by rounding (see next_leaf)
            t = max(t_exit, t) + 1e-6;
            continue;
        }
        behind = false;
        if (!loaded) {
            cell = value_cell(load_cell(leaf), leaf.size);
            loaded = true;
        }
        float f = cell_value(cell, cell_uvw(leaf, q));
        result = min(result, k * f / t);
        if (result < 0.01) return 0.0;
        t += max(f, 1e-4);
    }
    return clamp(result, 0.0, 1.0);
}

// Rotates a vector by a unit quaternion (x, y, z, w).
vec3 rotate(vec4 q, vec3 v) {
    vec3 t = 2.0 * cross(q.xyz, v);
    return v + q.w * t + cross(q.xyz, t);
}

uvec4 instance_texel(uint i, uint k) { return texelFetch(instance_texels, int(i * INSTANCE_TEXELS + k)); }
vec4 instance_vec4(uint i, uint k) { return uintBitsToFloat(instance_texel(i, k)); }

// Makes instance i's ADF the one find_leaf() and load_cell() read.
void select_instance_adf(uint i) {
    node_base = instance_texel(i, 2u).w;
    bucket_base = instance_texel(i, 3u).w;
    corner_base = instance_texel(i, 5u).w;
}

vec3 world_to_root(uint i, vec3 p) {
    vec4 q = vec4(p, 1.0);
    return vec3(dot(instance_vec4(i, 11u), q), dot(instance_vec4(i, 12u), q), dot(instance_vec4(i, 13u), q));
}
vec3 world_to_root_vector(uint i, vec3 v) {
    return vec3(dot(instance_vec4(i, 11u).xyz, v), dot(instance_vec4(i, 12u).xyz, v), dot(instance_vec4(i, 13u).xyz, v));
}
// A distance in instance i's root units times this bounds the world distance from below.
float least_world_per_root(uint i) { return instance_vec4(i, 10u).w; }

// ---- Effects between instances ----------------------------------------------------------------
// An instance's effects are traced in its own root units first, exactly as for a single ADF; the
// other instances are then found by walking the BVH from the world point (occlusion) or along the
// world ray towards the light (shadows). Each walk visits every node at most once.

// The way from p to a BVH node's box (its texels lo, hi), 0 inside it.
float box_gap(uvec4 lo, uvec4 hi, vec3 p) {
    return length(max(max(uintBitsToFloat(lo.xyz) - p, p - uintBitsToFloat(hi.xyz)), vec3(0.0)));
}

// ---- Walks of the BVH ----------------------------------------------------------------------------
// A depth-first walk of the BVH that stops at each leaf whose box passes the walk's test, for the
// caller to evaluate that instance outside the walk's loop: lavapipe runs a loop's body for the
// whole SIMD group, masked, so an evaluation inside it would cost every node visit. Callers loop
// with the test at the end for the same reason. Every node is visited at most once. The walks
// never nest (a walk's evaluation does not walk), so they share one stack, a global of the
// invocation: an array parameter would be copied in and out at every call.
uint walk_stack[BVH_MAX_DEPTH];
struct BvhWalk {
    uint node, top, visited;
};
BvhWalk bvh_walk() { return BvhWalk(0u, 0u, 0u); }
bool walk_over(BvhWalk w) { return w.visited >= 2u * scene_instances; }

const uint WALK_NEAR = 0u;          // boxes nearer to p than `bound`
const uint WALK_NEAR_OR_INSIDE = 1u;  // those, and the boxes that hold p; the nearer child first
const uint WALK_RAY = 2u;           // boxes the ray p + s l (inv: safe_inverse(l)) enters at s >= bound
const uint WALK_DONE = 0xFFFFFFFFu;

// The node of the next leaf the walk reaches whose box passes `test` and whose instance is not
// `skip` (lo, hi: its texels; lo.w its instance), or WALK_DONE when the walk is over.
uint next_walk_leaf(inout BvhWalk w, uint test, vec3 p, vec3 inv, float bound, uint skip, out uvec4 lo,
                    out uvec4 hi) {
    while (w.visited < 2u * scene_instances) {
        ++w.visited;
        uint node = w.node;
        lo = texelFetch(bvh_texels, int(BVH_NODE_TEXELS * node));
        hi = texelFetch(bvh_texels, int(BVH_NODE_TEXELS * node + 1u));
        bool passes;
        if (test == WALK_RAY) {
            vec3 ta = (uintBitsToFloat(lo.xyz) - p) * inv, tb = (uintBitsToFloat(hi.xyz) - p) * inv;
            vec3 tn = min(ta, tb), tf = max(ta, tb);
            passes = max(max(tn.x, tn.y), max(tn.z, bound)) <= min(min(tf.x, tf.y), tf.z);
        } else {
            float gap = box_gap(lo, hi, p);
            passes = gap < bound || (test == WALK_NEAR_OR_INSIDE && gap == 0.0);
        }
        if (passes && hi.w != BVH_LEAF && w.top < BVH_MAX_DEPTH) {
            uint near_child = node + 1u, far_child = lo.w;  // the left child is the next node
            if (test == WALK_NEAR_OR_INSIDE) {
                // The nearest instance is sought: the nearer child first, so that the best so far
                // soon passes over the other. (Where p is inside both, the left one.)
                float to_left = box_gap(texelFetch(bvh_texels, int(BVH_NODE_TEXELS * near_child)),
                                        texelFetch(bvh_texels, int(BVH_NODE_TEXELS * near_child + 1u)), p);
                float to_right = box_gap(texelFetch(bvh_texels, int(BVH_NODE_TEXELS * far_child)),
                                         texelFetch(bvh_texels, int(BVH_NODE_TEXELS * far_child + 1u)), p);
                if (to_right < to_left) {
                    far_child = node + 1u;
                    near_child = lo.w;
                }
            }
            walk_stack[w.top++] = far_child;
            w.node = near_child;
            continue;
        }
        bool found = passes && hi.w == BVH_LEAF && lo.w != skip;
        if (w.top == 0u) {
            w.visited = 2u * scene_instances;  // the walk is over
        } else {
            w.node = walk_stack[--w.top];
        }
        if (found) return node;
    }
    return WALK_DONE;
}

// The least world distance from p to the instances other than `skip`, if below `best`, else
// `best`: boxes of occupied cells farther than the best so far are passed over.
float others_distance(vec3 p, uint skip, float best) {
    BvhWalk walk = bvh_walk();
    uvec4 lo, hi;
    do {
        if (next_walk_leaf(walk, WALK_NEAR, p, vec3(0.0), best, skip, lo, hi) != WALK_DONE) {
            select_instance_adf(lo.w);
            best = min(best, field_value(world_to_root(lo.w, p)) * least_world_per_root(lo.w));
        }
    } while (!walk_over(walk));
    return best;
}

// The BVH leaves (node indices) of the instances other than `skip` whose boxes come nearer to p
// than `reach`, in the order others_distance() walks them, and false where there are more than
// NEAR_LEAVES: what an occlusion estimate's reads can find, gathered by one walk for all of them.
// 32: at 1,000 instances in the benchmark scene 8 overflowed at 74 % of the hit pixels, 32 at none
// (docs/performance-log.md).
const uint NEAR_LEAVES = 32u;
// The gathered leaves: globals of the invocation, as the walk's stack, so that no call copies them.
uint near_leaf_nodes[NEAR_LEAVES];
uint near_leaf_count = 0u;
bool near_leaves(vec3 p, uint skip, float reach) {
    BvhWalk walk = bvh_walk();
    uvec4 lo, hi;
    near_leaf_count = 0u;
    uint node;
    while ((node = next_walk_leaf(walk, WALK_NEAR, p, vec3(0.0), reach, skip, lo, hi)) != WALK_DONE) {
        if (near_leaf_count == NEAR_LEAVES) return false;
        near_leaf_nodes[near_leaf_count++] = node;
    }
    return true;
}

// others_distance() over the gathered leaves: of those, the ones it would evaluate, in its order.
// A leaf's ancestors' boxes hold its box, so where the leaf is nearer than the best so far they
// were too when the walk came by them: the result is others_distance()'s, bit for bit, wherever
// every leaf nearer than `best` is among the gathered ones. As in the walks, the loop passes over
// the far leaves first and evaluates the near one after it.
float leaves_distance(vec3 p, float best) {
    uint k = 0u;
    do {
        uint instance = INSTANCE_MISS;
        for (; k < near_leaf_count && instance == INSTANCE_MISS; ++k) {
            uint node = near_leaf_nodes[k];
            uvec4 lo = texelFetch(bvh_texels, int(BVH_NODE_TEXELS * node));
            uvec4 hi = texelFetch(bvh_texels, int(BVH_NODE_TEXELS * node + 1u));
            if (box_gap(lo, hi, p) < best) instance = lo.w;
        }
        if (instance != INSTANCE_MISS) {
            select_instance_adf(instance);
            best = min(best, field_value(world_to_root(instance, p)) * least_world_per_root(instance));
        }
    } while (k < near_leaf_count);
    return best;
}

// The soft shadow `result` so far, lowered by the instances other than `skip` that the world ray
// p + s l (l unit, s >= start) enters: each traced by soft_shadow() in its own root units.
float others_shadow(vec3 p, vec3 l, float start, uint skip, float result, float k) {
    vec3 inv = safe_inverse(l);
    BvhWalk walk = bvh_walk();
    uvec4 lo, hi;
    if (result > 0.0) do {
        if (next_walk_leaf(walk, WALK_RAY, p, inv, start, skip, lo, hi) != WALK_DONE) {
            uint j = lo.w;
            select_instance_adf(j);
            vec3 d = world_to_root_vector(j, l);
            float per_world = length(d);  // root units per world unit along l
            result = min(result, soft_shadow(world_to_root(j, p), d / per_world, start * per_world, k));
        }
    } while (!walk_over(walk) && result > 0.0);
    return result;
}

// ---- Ambient occlusion ---------------------------------------------------------------------------
// One estimate for the tracer's instances and the host's geometry, from distances read `radius`
// out from the surface point in directions fixed in the world: OCCLUSION_AXES axes (the upper
// half of a spherical Fibonacci set of twice as many points), each taken the way that leaves
// the surface, so that every point reads the same number of distances. A direction at cosine
// c to the normal counts as blocked by as much as the distance there falls short of half the
// way a plane through the point would leave (c radius / 2), up to c; the estimate is 1 less the
// blocked share of the cosines. A plane gives twice the reach, so the surface's own small relief
// and the field's error do not darken it, and the reads lie a whole radius off the surface,
// where the field is smooth. With the directions fixed and each weighted by its cosine, which is
// 0 where an axis turns round, the estimate changes continuously with the normal: neighbouring
// pixels differ only as much as their points and normals do (docs/performance-log.md, "The
// occlusion goals of issue 18").

// The k-th axis, unit: heights evenly spaced in (0, 1), turned by the golden angle.
vec3 occlusion_axis(uint k) {
    float z = 1.0 - (float(k) + 0.5) / float(OCCLUSION_AXES);
    float r = sqrt(max(1.0 - z * z, 0.0)), phi = 2.39996323 * float(k);
    return vec3(r * cos(phi), r * sin(phi), z);
}

// The estimate at a point p with unit normal n, in units in which the reads go `radius` far:
// with `own`, instance i's root units and its field; with `others`, the instances other than i
// too, at the world point pw (s world units per unit, at least; the directions taken there
// as they are). Without `own`, p and n are world values, pw = p and s = 1.
float occlusion_estimate(uint i, bool own, bool others, vec3 p, vec3 n, vec3 pw, float s, float radius) {
    // The linear part of the map to root units (rows 11..13), read once rather than per axis.
    mat3 to_local = own ? transpose(mat3(instance_vec4(i, 11u).xyz, instance_vec4(i, 12u).xyz, instance_vec4(i, 13u).xyz))
                        : mat3(1.0);
    float blocked = 0.0, cosines = 0.0;
    // Every read lies `radius` from the point and looks no farther than half of it: one walk
    // finds the instances they can meet, where they are few.
    bool gathered = others && near_leaves(pw, i, 1.501 * radius * s);  // a margin for rounding
    for (uint k = 0u; k < OCCLUSION_AXES; ++k) {
        vec3 w = occlusion_axis(k);
        vec3 local = own ? normalize(to_local * w) : w;
        float c = dot(n, local);
        if (c < 0.0) {
            w = -w;
            local = -local;
            c = -c;
        }
        if (!(c > 0.0)) continue;
        // Only a distance below the plane's half counts, so the walks pass over boxes beyond it.
        float reach = 0.5 * c * radius;
        float d = own ? min(field_value(p + radius * local), reach) : reach;
        if (others) {
            vec3 q = pw + (radius * s) * w;
            d = min(d, (gathered ? leaves_distance(q, d * s) : others_distance(q, i, d * s)) / s);
            if (own) select_instance_adf(i);
        }
        blocked += c * (1.0 - max(d, 0.0) / reach);
        cosines += c;
    }
    return cosines > 0.0 ? clamp(1.0 - blocked / cosines, 0.0, 1.0) : 1.0;
}

// Ambient occlusion at instance i's point p (root units, unit normal n) over OCCLUSION_RADIUS,
// and, with `others`, from the other instances at the same point in the world (pw; s: the least
// world units per root unit of i).
float ambient_occlusion(uint i, vec3 p, vec3 n, bool others, vec3 pw, float s) {
    return occlusion_estimate(i, true, others, p, n, pw, s, OCCLUSION_RADIUS);
}

// Ambient occlusion at a world point p (unit normal n) from the instances other than `skip`, for
// surfaces that are not an instance (the host's geometry), over `radius` world units.
float world_occlusion(vec3 p, vec3 n, float radius, uint skip) {
    return occlusion_estimate(skip, false, true, p, n, p, 1.0, radius);
}

// ---- Queries: distance and gradient at world points ---------------------------------------------

// a + b as a float and its rounding error (Knuth's TwoSum; `precise` keeps the compiler from
// simplifying the error away).
float two_sum(float a, float b, out float error) {
    precise float s = a + b;
    precise float b_part = s - a;
    precise float e = (a - (s - b_part)) + (b - b_part);
    error = e;
    return s;
}

// a * b as a float and its rounding error (Dekker's TwoProduct with Veltkamp's split: not fma,
// which a driver may compute as a multiply and an add, as lavapipe does).
float two_product(float a, float b, out float error) {
    precise float p = a * b;
    precise float ca = 4097.0 * a, cb = 4097.0 * b;
    precise float a_hi = ca - (ca - a), b_hi = cb - (cb - b);
    precise float a_lo = a - a_hi, b_lo = b - b_hi;
    precise float e = ((a_hi * b_hi - p) + a_hi * b_lo + a_lo * b_hi) + a_lo * b_lo;
    error = e;
    return p;
}

// dot(row.xyz, p) + row.w from the record's floats, rounded about once rather than at every
// operation: the products' rounding errors and the sums' are added at the end. A point in root units is then as near the exact map of the float coefficients as a float
// can be, which the C++ reference also computes (vkadf/query.h).
float accurate_row(vec4 row, vec3 p) {
    precise float s = row.w, e = 0.0;
    for (int k = 0; k < 3; ++k) {
        float product_error, sum_error;
        float product = two_product(row[k], p[k], product_error);
        s = two_sum(s, product, sum_error);
        e += sum_error + product_error;
    }
    precise float q = s + e;
    return q;
}
// rows: instance texels 11..13, the world-to-root map.
vec3 world_to_root_accurate(vec4 rows[3], vec3 p) {
    return vec3(accurate_row(rows[0], p), accurate_row(rows[1], p), accurate_row(rows[2], p));
}

// The value field_value() gives at a point (root units), to a float's rounding, and its gradient
// there (root units), both from one cell_field() (cell_value() as well would evaluate the cell
// twice): the reconstruction's own inside the root cube; outside it, along the axes on which the
// point lies past the cube, the gradient of the way to the nearest boundary point, and the
// reconstruction's along the others (the exact gradient of field_value's extension).
vec4 field_value_and_gradient(vec3 local) {
    vec3 inside = clamp(local, vec3(0.0), vec3(1.0));
    Leaf leaf = find_leaf(inside);
    vec3 uvw = cell_uvw(leaf, inside);
    ValueCell cell = value_cell(load_cell(leaf), leaf.size);
    vec4 field = cell_field(cell, uvw);
    vec3 gradient = field.yzw * leaf.scale;
    vec3 out_of_cube = local - inside;
    float beyond = length(out_of_cube);
    if (beyond > 0.0) {
        bvec3 clamped = notEqual(out_of_cube, vec3(0.0));
        gradient = mix(gradient, out_of_cube / beyond, clamped);
    }
    return vec4(field.x + beyond, gradient);
}

// The world gradient of instance i's distance value(world_to_root(p)) * s, from the gradient in
// root units: s times the transpose of the map's linear part (rows: texels 11..13).
vec3 world_gradient(vec4 rows[3], vec3 root_gradient, float s) {
    return (root_gradient.x * rows[0].xyz + root_gradient.y * rows[1].xyz + root_gradient.z * rows[2].xyz) * s;
}

// The world distance from p to the instance of BVH leaf (lo, hi) (its texels; lo.w the instance)
// and its world gradient: the ADF's value times its instance's least_world_per_root, for a map
// other than a similarity at least the way to the leaf's box (vkadf/query.h). The value and the
// gradient come from one descent.
vec4 leaf_distance(vec3 p, uvec4 lo, uvec4 hi) {
    uint k = lo.w;
    select_instance_adf(k);
    // The map's rows, read once for the point and for the gradient.
    vec4 rows[3] = vec4[3](instance_vec4(k, 11u), instance_vec4(k, 12u), instance_vec4(k, 13u));
    vec4 field = field_value_and_gradient(world_to_root_accurate(rows, p));
    float s = least_world_per_root(k);
    vec4 d = vec4(field.x * s, world_gradient(rows, field.yzw, s));
    // Under a map other than a similarity that is a lower bound of the world distance, and so is
    // the way to the box that holds the surface: the larger is the better one.
    float to_box = box_gap(lo, hi, p);
    vec3 box_lo = uintBitsToFloat(lo.xyz), box_hi = uintBitsToFloat(hi.xyz);
    if ((instance_texel(k, 0u).w & INSTANCE_SIMILARITY) == 0u && to_box > 0.0 && to_box > d.x)
        d = vec4(to_box, (p - clamp(p, box_lo, box_hi)) / to_box);
    return d;
}

vec4 no_distance() { return vec4(uintBitsToFloat(0x7F800000u), vec3(0.0)); }  // +inf, no gradient

// The least world distance from p over the instances and its world gradient (vkadf/query.h);
// `nearest`: the instance it comes from (INSTANCE_MISS, with no_distance(), when there are none).
// The walk goes to the nearer child first, and passes over boxes farther than the best so far
// unless p is inside them; of equal distances the first found wins.
vec4 scene_distance(vec3 p, out uint nearest) {
    vec4 best = no_distance();
    nearest = INSTANCE_MISS;
    BvhWalk walk = bvh_walk();
    uvec4 lo, hi;
    do {
        // Inside a box the instance may be nearer even than a negative best (inside two solids).
        if (next_walk_leaf(walk, WALK_NEAR_OR_INSIDE, p, vec3(0.0), best.x, INSTANCE_MISS, lo, hi) != WALK_DONE) {
            vec4 d = leaf_distance(p, lo, hi);
            if (d.x < best.x) {
                best = d;
                nearest = lo.w;
            }
        }
    } while (!walk_over(walk));
    return best;
}

// scene_distance() where the BVH is its root alone, one leaf (scene_instances == 1), without the
// walk: the walk would evaluate the leaf wherever it passes the walk's test.
vec4 lone_instance_distance(vec3 p, out uint nearest) {
    uvec4 lo = texelFetch(bvh_texels, 0), hi = texelFetch(bvh_texels, 1);
    vec4 best = no_distance();
    nearest = INSTANCE_MISS;
    float gap = box_gap(lo, hi, p);
    if (!(gap < best.x) && gap != 0.0) return best;  // the walk's test, for a p so far that gap overflows
    vec4 d = leaf_distance(p, lo, hi);
    if (d.x < best.x) {
        best = d;
        nearest = lo.w;
    }
    return best;
}

#endif
