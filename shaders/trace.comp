#version 450
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_samplerless_texture_functions : require
// Sphere tracing of ADF instances: one invocation per pixel. Rays follow docs/conventions.md. The
// world ray walks a BVH of the instances' bounds (layout.h, "Scenes"); in each instance it
// enters it is traced in that ADF's root units, and the nearest hit is kept. The walk in an
// ADF goes cell by cell: find the leaf at the ray's point, skip it whole if it is empty,
// otherwise load its 8 corners once and sphere-trace inside it until the ray leaves the cell
// or hits. A hit is refined by a secant step on the reconstruction and shaded with its
// analytic gradient. Every loop is bounded, whatever the data.
#include "scene.glsl"
#include "shading.glsl"

layout(constant_id = 2) const bool EFFECTS = false;       // SPEC_EFFECTS
layout(constant_id = 3) const bool MISSES_ONLY = false;   // SPEC_MISSES_ONLY: no tracing at all
layout(constant_id = 6) const bool FRAME_FROM_BUFFER = false;  // SPEC_FRAME_FROM_BUFFER: replayable frames

// The frame's camera and counts: pushed with each dispatch, or, for a command buffer recorded
// once and replayed, read from the binding's frame buffer that the host rewrites between frames.
layout(push_constant) uniform Push { TraceParams pushed; };
layout(set = 0, binding = BINDING_FRAME, std140) uniform Frame { TraceFrame frame; };
TraceParams params;

// One workgroup per 8x8 tile, as 64 invocations in Morton order: lavapipe's SIMD groups are 8
// consecutive invocations, which then cover a compact 4x2 block of pixels (rays that walk
// the same cells) instead of a thin 8x1 row.
layout(local_size_x = TRACE_WORKGROUP_X * TRACE_WORKGROUP_Y) in;

layout(set = 0, binding = BINDING_TILES) uniform usamplerBuffer tile_texels;

uvec2 tile_pixel() {
    uint i = gl_LocalInvocationIndex;
    uvec2 inside = uvec2((i & 1u) | ((i >> 1u) & 2u) | ((i >> 2u) & 4u),
                         ((i >> 1u) & 1u) | ((i >> 2u) & 2u) | ((i >> 3u) & 4u));
    uint code = texelFetch(tile_texels, int(floatBitsToUint(params.up.w) + gl_WorkGroupID.x)).x;
    uvec2 tile = uvec2(tile_x(code), tile_y(code));
    return tile * uvec2(TRACE_WORKGROUP_X, TRACE_WORKGROUP_Y) + inside;
}

// The colour target: rgba8 on every device; without a format (COLOUR_WITHOUT_FORMAT, needs
// shaderStorageImageWriteWithoutFormat) for the other colour formats the host may bind.
#ifdef COLOUR_WITHOUT_FORMAT
layout(set = 0, binding = BINDING_COLOUR) uniform writeonly image2D colour_image;
#else
layout(set = 0, binding = BINDING_COLOUR, rgba8) uniform writeonly image2D colour_image;
#endif
layout(set = 0, binding = BINDING_DEPTH, r32f) uniform writeonly image2D depth_image;
layout(set = 0, binding = BINDING_NORMAL, rgba32f) uniform writeonly image2D normal_image;
layout(set = 0, binding = BINDING_STATS, r32ui) uniform writeonly uimage2D stats_image;
layout(set = 0, binding = BINDING_HW_DEPTH, r32f) uniform writeonly image2D hw_depth_image;
layout(set = 0, binding = BINDING_INSTANCE_ID, r32ui) uniform writeonly uimage2D instance_image;

struct Hit {
    bool hit;
    float t;        // root units along the unit direction
    vec3 normal;    // unit, world
    uint level;
    uint steps;
    uint cells;
};

Hit miss() {
    Hit h;
    h.hit = false;
    h.t = 0.0;
    h.normal = vec3(0.0);
    h.level = 0u;
    h.steps = 0u;
    h.cells = 0u;
    return h;
}

// A note on cost: lavapipe runs 8 rays in lock-step and executes both sides of every branch
// under a mask, so what matters is the code inside the loops, not what the average ray takes.
// The loops therefore only walk cells and step; the hit is refined and shaded once, after them,
// with the cell that was loaded last (a secant step on the local reconstruction).
// The ray o + t d (root units, d a unit vector) through the ADF at node_base etc., from t_start
// up to t_limit and within max_steps steps.
Hit trace(vec3 o, vec3 d, float t_start, float t_limit, uint max_steps) {
    Hit h = miss();

    // The root cube is [0,1]^3 in root units (safe_inverse: no NaN where o lies on a plane).
    vec3 inv = safe_inverse(d);
    vec3 ta = (vec3(0.0) - o) * inv, tb = (vec3(1.0) - o) * inv;
    vec3 tn = min(ta, tb), tf = max(ta, tb);
    float t = max(max(tn.x, tn.y), max(tn.z, t_start));
    float t_leave = min(min(min(tf.x, tf.y), tf.z), t_limit);
    if (t >= t_leave) return h;
    // From here on t counts from where the ray enters the root cube, so that it stays below
    // sqrt(3) whatever the eye's distance: the nudge past a cell face must not round away.
    const float t_enter = t;
    o += t_enter * d;
    t_leave -= t_enter;
    t = 0.0;

    const float eps = params.eye.w;
    const float step_scale = params.forward.w;
    const float nudge = 1e-6;  // past a cell face, so the next lookup lands in the next cell
    const float secant_band = uintBitsToFloat(header_hash().w);  // the build's max error
    float t_prev = t, f_prev = 1.0, f_hit = 0.0;
    ValueCell value;
    // Clear leaves (layout.h) hold no hit while the hit epsilon is at most the max error their
    // bound was taken against; a larger epsilon traces them as surface leaves.
    const bool cross_clear = (params.size.w & TRACE_CROSS_CLEAR) != 0u && eps <= secant_band;
    const uint crossed_kind = cross_clear ? KIND_CLEAR : KIND_EMPTY;

    // The walk: cross empty and clear leaves with descents alone, then sphere-trace one surface leaf
    // with its corners loaded once; again, until a hit or the ray leaves the root cube. The
    // crossing is a loop of its own because lavapipe runs a loop's body for all 8 lanes of a
    // SIMD group while any lane needs it: a lane in empty space must not make the group load
    // corners for each leaf it crosses. Both loops are bounded whatever the data.
    Leaf leaf = find_leaf(o);
    h.cells++;
    uint crossed = 0u;
    for (uint iteration = 0u; iteration < 4u * max_steps && h.steps < max_steps; ++iteration) {
        for (; crossed < 4u * max_steps && (leaf.type == KIND_EMPTY || leaf.type == crossed_kind); ++crossed) {
            float t_exit = cell_exit(leaf, o, inv);
            bool behind = t_exit < t;  // only by rounding: the point is in the leaf
            t = max(t_exit, t) + nudge;
            if (t > t_leave) return h;
            leaf = next_leaf(leaf, o, d, inv, t, behind);
            h.cells++;
        }
        if (leaf.type == KIND_EMPTY || leaf.type == crossed_kind) return h;
        float t_exit = cell_exit(leaf, o, inv);
        value = value_cell(load_cell(leaf), leaf.size);
        // The cell's coordinates are linear in t: one multiply-add per step. No clamp: the
        // steps stay inside the cell up to rounding, where the cubics extend smoothly.
        vec3 uvw_at_0 = o * leaf.scale - leaf.origin, uvw_per_t = d * leaf.scale;
        while (h.steps < max_steps) {
            float f = cell_value(value, uvw_at_0 + t * uvw_per_t);
            h.steps++;
            if (f < eps) {
                h.hit = true;
                f_hit = f;
                break;
            }
            // Within the ADF's error bound of the surface, where grazing rays creep in by
            // tiny sphere steps, a secant step from the last two samples goes to the root of
            // the field's local line at once. It is at most twice the sphere step, so what it
            // leaves unchecked is shorter than that bound: a sheet it could skip is thinner
            // than the error the build allowed.
            float step = f * step_scale;
            if (f < secant_band && f < f_prev) step = clamp(f * (t - t_prev) / (f_prev - f), step, 2.0 * step);
            t_prev = t;
            f_prev = f;
            t += step;
            if (t >= t_exit) break;
        }
        if (h.hit) break;
        t = max(t, t_exit) + nudge;
        if (t > t_leave) break;
        leaf = next_leaf(leaf, o, d, inv, t, false);
        h.cells++;
    }
    if (!h.hit) return h;

    // One secant step on g(t) = F(o + t d) from the last two samples, then one full
    // reconstruction for the normal. A second step changed no image score (bunny at 1e-3 and
    // 2e-4) and cost 4% of the frame.
    float denominator = f_hit - f_prev;
    if (abs(denominator) >= 1e-12)
        t = clamp(t - f_hit * (t - t_prev) / denominator, t_prev, t + 4.0 * eps);
    vec4 f = cell_field(value, cell_uvw(leaf, o + t * d));
    h.t = t_enter + t;
    h.normal = normalize(f.yzw);
    h.level = leaf.level;
    return h;
}

// The ray of pixel coordinates (x, y) in instance i's root units, as a unit vector, and the world
// units per root unit along it.
vec3 instance_ray(uint i, float x, float y, vec3 world_direction, out float world_per_root) {
    vec3 forward = instance_vec4(i, 1u).xyz, right = instance_vec4(i, 2u).xyz, up = instance_vec4(i, 3u).xyz;
    vec3 direction = forward + x * right + y * up;
    float similar_scale = instance_vec4(i, 1u).w;
    world_per_root = similar_scale > 0.0 ? similar_scale : length(world_direction) / length(direction);
    return normalize(direction);
}

// Where the world ray eye + s D enters and leaves the box [lo, hi] (s >= 0; inv:
// safe_inverse(D)); the entry is +inf where it misses the box.
vec2 box_span(vec3 lo, vec3 hi, vec3 inv) {
    vec3 ta = (lo - params.eye.xyz) * inv, tb = (hi - params.eye.xyz) * inv;
    vec3 tn = min(ta, tb), tf = max(ta, tb);
    float s_in = max(max(tn.x, tn.y), max(tn.z, 0.0)), s_out = min(min(tf.x, tf.y), tf.z);
    return vec2(s_in <= s_out ? s_in : uintBitsToFloat(0x7F800000u), s_out);
}
float box_entry(vec3 lo, vec3 hi, vec3 inv) { return box_span(lo, hi, inv).x; }

struct SceneHit {
    Hit hit;
    uint instance;  // INSTANCE_MISS on a miss
    uint visits;    // instances entered
    float t;        // world units along the unit world ray
    vec3 direction; // the ray in the hit instance's root units
};

// The next instance of the depth-first walk of the BVH (nearer child first) whose box the world ray
// enters before the nearest hit so far (`best_t`), or false when the walk is over. `node`, `stack`,
// `top` and `visited` carry the walk from one call to the next; every node is visited at most once.
// The walk is a loop of its own, apart from the tracing: lavapipe runs 8 rays in lock-step, and
// a ray that walks nodes while another traces an instance would make the group trace once for
// each ray's instances in turn; walking first, every ray of the group traces its next instance
// in the same pass. Its stack is the walks' shared global (scene.glsl, "Walks of the BVH").
bool next_instance(vec3 inv, float d_length, float best_t, uint instances, inout uint node, inout uint top,
                   inout uint visited, out uint instance, out vec2 instance_span) {
    instance = INSTANCE_MISS;
    instance_span = vec2(0.0);
    while (visited < 2u * instances) {
        ++visited;
        uvec4 lo = texelFetch(bvh_texels, int(BVH_NODE_TEXELS * node));
        uvec4 hi = texelFetch(bvh_texels, int(BVH_NODE_TEXELS * node + 1u));
        vec2 span = box_span(uintBitsToFloat(lo.xyz), uintBitsToFloat(hi.xyz), inv);
        bool enters = span.x * d_length < best_t;
        if (enters && hi.w != BVH_LEAF && top < BVH_MAX_DEPTH) {
            // The nearer child first: once it holds a hit, the farther one (tested again when it
            // comes off the stack) is passed over where it starts beyond that hit. A child the
            // ray does not enter before the nearest hit so far is not visited at all: the hit
            // only comes nearer, so its own test would fail too, after a pass of the loop (and of
            // the ray's whole SIMD group) for nothing.
            uint left = node + 1u, right = lo.w;
            float s_left = box_entry(uintBitsToFloat(texelFetch(bvh_texels, int(BVH_NODE_TEXELS * left)).xyz),
                                     uintBitsToFloat(texelFetch(bvh_texels, int(BVH_NODE_TEXELS * left + 1u)).xyz), inv);
            float s_right = box_entry(uintBitsToFloat(texelFetch(bvh_texels, int(BVH_NODE_TEXELS * right)).xyz),
                                      uintBitsToFloat(texelFetch(bvh_texels, int(BVH_NODE_TEXELS * right + 1u)).xyz), inv);
            bool left_enters = s_left * d_length < best_t, right_enters = s_right * d_length < best_t;
            if (left_enters || right_enters) {
                bool right_first = right_enters && (!left_enters || s_right < s_left);
                if (left_enters && right_enters) walk_stack[top++] = right_first ? left : right;
                node = right_first ? right : left;
                continue;
            }
        }
        bool found = enters && hi.w == BVH_LEAF;
        if (found) {
            instance = lo.w;
            instance_span = span;
        }
        if (top == 0u) {
            visited = 2u * instances;  // the walk is over
        } else {
            node = walk_stack[--top];
        }
        if (found) return true;
    }
    return false;
}

// The nearest hit of the world ray eye + s D over all instances: each instance the BVH walk finds
// (next_instance) is traced, and the steps and cells of all of them count against the ray's
// budget.
SceneHit trace_scene(vec3 D, float x, float y) {
    SceneHit best;
    best.hit = miss();
    best.instance = INSTANCE_MISS;
    best.visits = 0u;
    best.t = uintBitsToFloat(0x7F800000u);
    best.direction = vec3(0.0);
    const uint instances = floatBitsToUint(params.right.w);
    const uint max_steps = max_steps_of(params.size.z);
    const float d_length = length(D);
    vec3 inv = safe_inverse(D);
    uint steps = 0u, cells = 0u;
    uint top = 0u, node = 0u, visited = 0u, i;
    vec2 span;
    // A loop that tests at its end: lavapipe runs a loop's body, masked, as long as one lane of
    // the group is in it, and a test at the top would run the whole trace once more, for no lane.
    if (next_instance(inv, d_length, best.t, instances, node, top, visited, i, span)) do {
        float world_per_root;
        vec3 d = instance_ray(i, x, y, D, world_per_root);
        vec3 o = instance_vec4(i, 0u).xyz;
        // Of several instances, each is traced only within its box of occupied cells (no hit
        // lies outside it), not across its whole root cube; one instance is traced from its
        // root cube's face, as a single ADF always was. The box in root units is tighter than
        // the world box the BVH holds where the instance is rotated: a ray that misses it is
        // not traced at all.
        float t_start = 0.0, t_limit = best.t / world_per_root;  // +inf until something is hit
        bool traced = true;
        if (instances > 1u) {
            t_start = max(span.x * d_length / world_per_root - 1e-4, 0.0);
            t_limit = min(t_limit, span.y * d_length / world_per_root + 1e-4);
            vec3 inv_d = safe_inverse(d);
            vec3 ta = (instance_vec4(i, 14u).xyz - 1e-4 - o) * inv_d, tb = (instance_vec4(i, 15u).xyz + 1e-4 - o) * inv_d;
            vec3 tn = min(ta, tb), tf = max(ta, tb);
            t_limit = min(t_limit, min(min(tf.x, tf.y), tf.z));
            traced = max(max(max(tn.x, tn.y), tn.z), t_start) <= t_limit;
        }
        if (traced) {
            ++best.visits;
            select_instance_adf(i);
            Hit h = trace(o, d, t_start, t_limit, max_steps - steps);
            steps += h.steps;
            cells += h.cells;
            if (h.hit && h.t * world_per_root < best.t) {
                best.hit = h;
                best.instance = i;
                best.t = h.t * world_per_root;
                best.direction = d;
            }
        }
    } while (steps < max_steps && next_instance(inv, d_length, best.t, instances, node, top, visited, i, span));
    best.hit.steps = steps;
    best.hit.cells = cells;
    return best;
}

void main() {
    if (FRAME_FROM_BUFFER) {
        params = frame.params;
        if (MISSES_ONLY) params.up.w = uintBitsToFloat(frame.tiles.x);  // the misses follow the traced tiles
    } else {
        params = pushed;
    }
    uvec2 pixel = tile_pixel();
    scene_instances = floatBitsToUint(params.right.w);
    uint width = params.size.x, height = params.size.y;
    if (pixel.x >= width || pixel.y >= height) return;

    // The world ray (see TraceParams); each instance gets it in its own root units.
    float x = 2.0 * (float(pixel.x) + 0.5) / float(width) - 1.0;
    float y = 1.0 - 2.0 * (float(pixel.y) + 0.5) / float(height);
    vec3 world_direction = params.forward.xyz + x * params.right.xyz + y * params.up.xyz;

    // The misses-only variant writes the tiles whose rays, the host found, cannot reach a cell
    // that can hold the surface: the same outputs as a ray that misses, without the tracer's code.
    SceneHit scene;
    if (MISSES_ONLY) {
        scene.hit = miss();
        scene.instance = INSTANCE_MISS;
        scene.visits = 0u;
        scene.t = 0.0;
        scene.direction = vec3(0.0);
    } else {
        scene = trace_scene(world_direction, x, y);
    }
    Hit h = scene.hit;
    uint i = scene.instance;

    ivec2 p = ivec2(pixel);
    uint view = view_of(params.size.z);
    uint outputs = params.size.w;
    uint max_steps = max_steps_of(params.size.z);
    vec3 colour = background_colour();
    vec3 normal = vec3(0.0);
    if (h.hit) {
        // Shading happens in the hit instance's root units when its transform is a similarity
        // (angles are kept), otherwise in world space with the normal matrix.
        select_instance_adf(i);
        bool similar = (instance_texel(i, 0u).w & INSTANCE_SIMILARITY) != 0u;
        vec3 f = normalize(instance_vec4(i, 1u).xyz), r = normalize(instance_vec4(i, 2u).xyz), u = normalize(instance_vec4(i, 3u).xyz);
        vec3 world_normal;
        if (similar) {
            world_normal = rotate(instance_vec4(i, 4u), h.normal);
        } else {
            mat3 normal_matrix = transpose(mat3(instance_vec4(i, 5u).xyz, instance_vec4(i, 6u).xyz, instance_vec4(i, 7u).xyz));
            world_normal = normalize(normal_matrix * h.normal);
        }
        normal = world_normal;
        vec3 shading_normal = similar ? h.normal : world_normal;
        if (!similar) {
            f = normalize(params.forward.xyz);
            r = normalize(params.right.xyz);
            u = normalize(params.up.xyz);
        }
        float shadow = 1.0, occlusion = 1.0;
        if (EFFECTS) {
            vec3 hit = instance_vec4(i, 0u).xyz + h.t * scene.direction;
            bool shaded = view == VIEW_SHADED;
            bool others = floatBitsToUint(params.right.w) > 1u;
            vec3 world_hit = params.eye.xyz + scene.t * normalize(world_direction);
            float s = least_world_per_root(i);
            if ((shaded && (outputs & SHADE_SOFT_SHADOWS) != 0u) || view == VIEW_SHADOW) {
                // The key light in root units (f, r, u are the camera's there for a similarity,
                // the world's otherwise) and in the world.
                vec3 light = key_light(f, r, u);
                vec3 world_light = similar ? rotate(instance_vec4(i, 4u), light) : light;
                if (!similar) light = normalize(world_to_root_vector(i, world_light));
                shadow = soft_shadow(hit + h.normal * 2e-3, light, 2e-3, SOFT_SHADOW_SHARPNESS);
                if (others && shadow > 0.0)
                    shadow = others_shadow(world_hit + normal * (2e-3 * s), world_light, 2e-3 * s, i, shadow,
                                           SOFT_SHADOW_SHARPNESS);
                select_instance_adf(i);
            }
            if ((shaded && (outputs & SHADE_AMBIENT_OCCLUSION) != 0u) || view == VIEW_OCCLUSION)
                occlusion = ambient_occlusion(i, hit, h.normal, others, world_hit, s);
        }
        if (view == VIEW_OCCLUSION) colour = vec3(occlusion);
        else if (view == VIEW_SHADOW) colour = vec3(shadow);
        else if (view == VIEW_NORMALS) colour = world_normal * 0.5 + 0.5;
        else if (view == VIEW_LEVEL_HEATMAP) colour = heat(float(h.level) / float(max(instance_texel(i, 6u).w, 1u)));
        else if (view == VIEW_STEPS_HEATMAP) colour = heat(float(h.steps) / float(max_steps_for_heat(max_steps)));
        else colour = shade(shading_normal, f, r, u, shadow, occlusion) * instance_vec4(i, 10u).rgb;
    } else if (view == VIEW_STEPS_HEATMAP) {
        colour = heat(float(h.steps) / float(max_steps_for_heat(max_steps))) * 0.5;
    }
    // The misses-only variant's colour is one of four constants, converted at compile time: the
    // conversion's pow() at run time was a quarter of that variant's cost on lavapipe.
    bool linear = (outputs & OUTPUT_LINEAR_COLOUR) != 0u;
    vec3 miss_linear = view == VIEW_STEPS_HEATMAP ? heat(0.0) * 0.5 : background_colour();
    vec3 miss_srgb = view == VIEW_STEPS_HEATMAP ? linear_to_srgb(heat(0.0) * 0.5) : linear_to_srgb(background_colour());
    vec3 written = MISSES_ONLY ? (linear ? miss_linear : miss_srgb) : (linear ? colour : linear_to_srgb(colour));
    float alpha = !h.hit && (outputs & OUTPUT_TRANSPARENT_MISSES) != 0u ? 0.0 : 1.0;
    if (view == VIEW_OCCLUSION || view == VIEW_SHADOW) {  // the factors as they are
        written = h.hit ? colour : vec3(0.0);
        alpha = h.hit ? 1.0 : 0.0;
    }
    imageStore(colour_image, p, vec4(written, alpha));
    if ((outputs & OUTPUT_DEPTH) != 0u)
        imageStore(depth_image, p, vec4(h.hit ? scene.t : uintBitsToFloat(0x7F800000u)));
    if ((outputs & OUTPUT_NORMAL) != 0u)
        imageStore(normal_image, p, h.hit ? vec4(normal, 1.0) : vec4(0.0));
    if ((outputs & OUTPUT_STATS) != 0u)
        imageStore(stats_image, p, uvec4(stats_word(h.steps, h.cells)));
    if ((outputs & OUTPUT_HW_DEPTH) != 0u) {
        float depth = 1.0;
        if (h.hit) {
            vec4 hit = vec4(instance_vec4(i, 0u).xyz + h.t * scene.direction, 1.0);
            depth = dot(instance_vec4(i, 8u), hit) / dot(instance_vec4(i, 9u), hit);
        }
        imageStore(hw_depth_image, p, vec4(depth));
    }
    if ((outputs & OUTPUT_INSTANCE) != 0u)
        imageStore(instance_image, p, uvec4(instance_target_word(h.hit ? instance_texel(i, 7u).w : INSTANCE_MISS, scene.visits)));
}
