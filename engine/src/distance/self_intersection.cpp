// Self-intersection proof for the automatic sign (see self_intersection.h).
//
// Every step is a sign of a floating-point expression whose rounding error is bounded
// (Shewchuk's orient3d filter, and dot products with a forward error bound): a sign counts
// only when the value clears its bound. A pair is disjoint when one of a few planes provably
// separates the triangles; where no plane does, it counts as intersecting. The planes tried:
//   - no shared vertex: the two face planes and the 9 edge-edge cross products (the separating
//     axis theorem: two disjoint triangles are always separated along one of them);
//   - one shared vertex v: each face's exact plane (orient3d), then planes through v, on
//     which both triangles less v must lie strictly apart;
//   - a shared edge: the triangles meet beyond it only if coplanar and on the same side, so
//     either the fourth point is off the first plane, or the two apexes lie on opposite sides.
#include "distance/self_intersection.h"

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <limits>

#include <embree3/rtcore.h>

#include "distance/embree_scene.h"

namespace vkadf {
namespace {

constexpr double kEps = std::numeric_limits<double>::epsilon() / 2.0;  // unit roundoff 2^-53

// Shewchuk's orient3d with his static filter: the sign of det[a-d, b-d, c-d] (positive when d
// lies below the plane of a, b, c seen counterclockwise), 0 when the bound cannot tell.
double orient3d_value(const glm::dvec3& a, const glm::dvec3& b, const glm::dvec3& c, const glm::dvec3& d) {
    const double adx = a.x - d.x, bdx = b.x - d.x, cdx = c.x - d.x;
    const double ady = a.y - d.y, bdy = b.y - d.y, cdy = c.y - d.y;
    const double adz = a.z - d.z, bdz = b.z - d.z, cdz = c.z - d.z;
    const double bdxcdy = bdx * cdy, cdxbdy = cdx * bdy;
    const double cdxady = cdx * ady, adxcdy = adx * cdy;
    const double adxbdy = adx * bdy, bdxady = bdx * ady;
    const double det = adz * (bdxcdy - cdxbdy) + bdz * (cdxady - adxcdy) + cdz * (adxbdy - bdxady);
    const double permanent = (std::abs(bdxcdy) + std::abs(cdxbdy)) * std::abs(adz) +
                             (std::abs(cdxady) + std::abs(adxcdy)) * std::abs(bdz) +
                             (std::abs(adxbdy) + std::abs(bdxady)) * std::abs(cdz);
    const double bound = (7.0 + 56.0 * kEps) * kEps * permanent;
    return std::abs(det) > bound ? det : 0.0;
}
int orient3d(const glm::dvec3& a, const glm::dvec3& b, const glm::dvec3& c, const glm::dvec3& d) {
    const double det = orient3d_value(a, b, c, d);
    return det > 0.0 ? 1 : (det < 0.0 ? -1 : 0);
}

// Does segment pq certainly miss triangle t? Either both ends lie strictly on one side of its
// plane, or the line pq passes certainly outside one of its edges: the orientations of the
// line against the three edges are not all of one sign (two certain and opposite).
bool segment_misses(const glm::dvec3& p, const glm::dvec3& q, const glm::dvec3 t[3]) {
    const int sp = orient3d(t[0], t[1], t[2], p), sq = orient3d(t[0], t[1], t[2], q);
    if (sp != 0 && sp == sq) return true;
    const int e0 = orient3d(p, q, t[0], t[1]), e1 = orient3d(p, q, t[1], t[2]), e2 = orient3d(p, q, t[2], t[0]);
    const bool positive = e0 > 0 || e1 > 0 || e2 > 0, negative = e0 < 0 || e1 < 0 || e2 < 0;
    return positive && negative;
}

// dot(n, x - o) and a bound on its rounding error (the subtraction and the 3-term dot
// product: below 5 eps * sum |n_i| (|x_i| + |o_i|), doubled for margin).
struct Projection {
    double value, error;
};
Projection project(const glm::dvec3& n, const glm::dvec3& x, const glm::dvec3& o) {
    const glm::dvec3 d = x - o;
    const double value = n.x * d.x + n.y * d.y + n.z * d.z;
    const double scale = std::abs(n.x) * (std::abs(x.x) + std::abs(o.x)) +
                         std::abs(n.y) * (std::abs(x.y) + std::abs(o.y)) +
                         std::abs(n.z) * (std::abs(x.z) + std::abs(o.z));
    return {value, 10.0 * kEps * scale};
}

// Does the plane through o with normal n put a[] strictly on one side and b[] strictly on the
// other (o itself may be a shared vertex, which projects to exactly 0)?
bool separates(const glm::dvec3& n, const glm::dvec3& o, const glm::dvec3* a, int na, const glm::dvec3* b, int nb) {
    if (!(std::abs(n.x) + std::abs(n.y) + std::abs(n.z) > 0.0)) return false;
    double a_lo = INFINITY, a_hi = -INFINITY, b_lo = INFINITY, b_hi = -INFINITY;
    for (int i = 0; i < na; ++i) {
        const Projection p = project(n, a[i], o);
        a_lo = std::min(a_lo, p.value - p.error), a_hi = std::max(a_hi, p.value + p.error);
    }
    for (int i = 0; i < nb; ++i) {
        const Projection p = project(n, b[i], o);
        b_lo = std::min(b_lo, p.value - p.error), b_hi = std::max(b_hi, p.value + p.error);
    }
    return a_hi < b_lo || b_hi < a_lo;
}

// Does the plane through the shared vertex v with normal n put the other vertices of one
// triangle strictly on one side and those of the other strictly on the other? Then the two
// triangles (cones from v, near v) meet only in v.
bool separates_at(const glm::dvec3& n, const glm::dvec3& v, const glm::dvec3 a[2], const glm::dvec3 b[2]) {
    if (!(std::abs(n.x) + std::abs(n.y) + std::abs(n.z) > 0.0)) return false;
    double a_lo = INFINITY, a_hi = -INFINITY, b_lo = INFINITY, b_hi = -INFINITY;
    for (int i = 0; i < 2; ++i) {
        const Projection p = project(n, a[i], v), q = project(n, b[i], v);
        a_lo = std::min(a_lo, p.value - p.error), a_hi = std::max(a_hi, p.value + p.error);
        b_lo = std::min(b_lo, q.value - q.error), b_hi = std::max(b_hi, q.value + q.error);
    }
    return (a_hi < 0.0 && b_lo > 0.0) || (b_hi < 0.0 && a_lo > 0.0);
}

// The separating axis theorem for disjoint triangles (no shared vertex): closed sets, so
// disjoint ones lie strictly apart along a face normal or an edge-edge cross product.
bool disjoint_apart(const glm::dvec3 a[3], const glm::dvec3 b[3]) {
    // Each face plane, exactly: the other triangle strictly on one side.
    for (int pass = 0; pass < 2; ++pass) {
        const glm::dvec3* p = pass == 0 ? a : b;
        const glm::dvec3* q = pass == 0 ? b : a;
        const int s0 = orient3d(p[0], p[1], p[2], q[0]);
        if (s0 != 0 && s0 == orient3d(p[0], p[1], p[2], q[1]) && s0 == orient3d(p[0], p[1], p[2], q[2])) return true;
    }
    const glm::dvec3 ea[3] = {a[1] - a[0], a[2] - a[1], a[0] - a[2]};
    const glm::dvec3 eb[3] = {b[1] - b[0], b[2] - b[1], b[0] - b[2]};
    for (const glm::dvec3& u : ea)
        for (const glm::dvec3& v : eb)
            if (separates(glm::cross(u, v), a[0], a, 3, b, 3)) return true;
    // Near-coplanar pairs: in-plane axes (each edge's perpendicular within either face).
    const glm::dvec3 na = glm::cross(ea[0], -ea[2]), nb = glm::cross(eb[0], -eb[2]);
    for (const glm::dvec3& e : ea)
        if (separates(glm::cross(na, e), a[0], a, 3, b, 3)) return true;
    for (const glm::dvec3& e : eb)
        if (separates(glm::cross(nb, e), a[0], a, 3, b, 3)) return true;
    return false;
}

}  // namespace

bool triangles_may_intersect(const glm::dvec3 a[3], const glm::dvec3 b[3], const glm::ivec2* shared, int shared_count) {
    if (shared_count >= 3) return true;  // the same triangle twice
    if (shared_count == 0) return !disjoint_apart(a, b);
    if (shared_count == 2) {
        // Shared edge (u, v), apexes a[ka], b[kb]: they meet beyond the edge only when b's apex
        // lies in a's plane and on a's side of the line uv.
        const glm::dvec3 u = a[shared[0].x], v = a[shared[1].x];
        const glm::dvec3 pa = a[3 - shared[0].x - shared[1].x], pb = b[3 - shared[0].y - shared[1].y];
        if (orient3d(u, v, pa, pb) != 0) return false;
        // Opposite sides of the line: (e x (pa - u)) . (e x (pb - u)) < 0, with a generous bound
        // (three rounded subtractions, two cross products, one dot: well under 64 eps of the
        // product of the magnitudes).
        const glm::dvec3 e = v - u, da = pa - u, db = pb - u;
        const glm::dvec3 ca = glm::cross(e, da), cb = glm::cross(e, db);
        const double dot = glm::dot(ca, cb);
        auto l1 = [](const glm::dvec3& x) { return std::abs(x.x) + std::abs(x.y) + std::abs(x.z); };
        const double bound = 64.0 * kEps * l1(e) * l1(e) * l1(da) * l1(db) * 4.0;
        return !(dot < -bound);
    }
    // One shared vertex v: the others of each triangle must lie apart from v and each other.
    const int ia = shared[0].x, ib = shared[0].y;
    const glm::dvec3 v = a[ia];
    const glm::dvec3 oa[2] = {a[(ia + 1) % 3], a[(ia + 2) % 3]};
    const glm::dvec3 ob[2] = {b[(ib + 1) % 3], b[(ib + 2) % 3]};
    // A face's exact plane with the other triangle's two free vertices strictly on one side.
    const int sb0 = orient3d(v, oa[0], oa[1], ob[0]), sb1 = orient3d(v, oa[0], oa[1], ob[1]);
    if (sb0 != 0 && sb0 == sb1) return false;
    const int sa0 = orient3d(v, ob[0], ob[1], oa[0]), sa1 = orient3d(v, ob[0], ob[1], oa[1]);
    if (sa0 != 0 && sa0 == sa1) return false;
    // Beyond v, the two meet only if the far edge of one meets the other: where the planes are
    // distinct, each triangle meets their common line in a segment from v to its far edge, and
    // the shorter of two such segments running the same way ends inside the other triangle
    // (and likewise for two overlapping corners in one plane).
    const glm::dvec3 ta[3] = {a[0], a[1], a[2]}, tb[3] = {b[0], b[1], b[2]};
    if (segment_misses(oa[0], oa[1], tb) && segment_misses(ob[0], ob[1], ta)) return false;
    // Planes through v: the edge-edge cross products, and in-plane lines along the bisectors
    // of the gaps between the two corners (for flat fans).
    const glm::dvec3 ua[2] = {glm::normalize(oa[0] - v), glm::normalize(oa[1] - v)};
    const glm::dvec3 ub[2] = {glm::normalize(ob[0] - v), glm::normalize(ob[1] - v)};
    for (const glm::dvec3& x : ua)
        for (const glm::dvec3& y : ub)
            if (separates_at(glm::cross(x, y), v, oa, ob)) return false;
    const glm::dvec3 na = glm::cross(oa[0] - v, oa[1] - v), nb = glm::cross(ob[0] - v, ob[1] - v);
    for (const glm::dvec3& n : {na, nb})
        for (const glm::dvec3& x : ua)
            for (const glm::dvec3& y : ub)
                for (double s : {1.0, -1.0})
                    if (separates_at(glm::cross(n, x + s * y), v, oa, ob)) return false;
    return true;
}

namespace {

// Embree calls back on its TBB threads, handed the work through TBB, whose synchronisation
// ThreadSanitizer cannot see (Debian's TBB is uninstrumented): the state is published with a
// release store before the Embree calls and every callback begins with the acquire load; every
// callback ends with a release increment that the caller acquires after the calls. So the
// happens-before that TBB provides both ways is also one TSan sees.
struct CollideState {
    std::atomic<bool> published{false};
    std::atomic<std::size_t> callbacks{0};
    const Mesh* mesh;
    const std::vector<std::uint32_t>* merged;
    std::vector<std::array<float, 6>> bounds;
    std::atomic<std::size_t> pairs{0};
    std::atomic<std::uint64_t> first{~std::uint64_t(0)};
};

void triangle_bounds(const RTCBoundsFunctionArguments* args) {
    auto* state = static_cast<CollideState*>(args->geometryUserPtr);
    (void)state->published.load(std::memory_order_acquire);
    const std::array<float, 6>& b = state->bounds[args->primID];
    args->bounds_o->lower_x = b[0], args->bounds_o->lower_y = b[1], args->bounds_o->lower_z = b[2];
    args->bounds_o->upper_x = b[3], args->bounds_o->upper_y = b[4], args->bounds_o->upper_z = b[5];
    state->callbacks.fetch_add(1, std::memory_order_acq_rel);
}

void collide(void* user, RTCCollision* collisions, unsigned count) {
    auto* state = static_cast<CollideState*>(user);
    (void)state->published.load(std::memory_order_acquire);
    const Mesh& mesh = *state->mesh;
    const std::vector<std::uint32_t>& merged = *state->merged;
    for (unsigned k = 0; k < count; ++k) {
        std::uint32_t i = collisions[k].primID0, j = collisions[k].primID1;
        if (i == j) continue;
        if (i > j) std::swap(i, j);
        const glm::uvec3 ti = mesh.triangles[i], tj = mesh.triangles[j];
        const std::uint32_t mi[3] = {merged[ti.x], merged[ti.y], merged[ti.z]};
        const std::uint32_t mj[3] = {merged[tj.x], merged[tj.y], merged[tj.z]};
        glm::ivec2 shared[3];
        int n = 0;
        for (int x = 0; x < 3; ++x)
            for (int y = 0; y < 3; ++y)
                if (mi[x] == mj[y] && n < 3) shared[n++] = {x, y};
        const glm::dvec3 a[3] = {glm::dvec3(mesh.positions[ti.x]), glm::dvec3(mesh.positions[ti.y]),
                                 glm::dvec3(mesh.positions[ti.z])};
        const glm::dvec3 b[3] = {glm::dvec3(mesh.positions[tj.x]), glm::dvec3(mesh.positions[tj.y]),
                                 glm::dvec3(mesh.positions[tj.z])};
        if (!triangles_may_intersect(a, b, shared, n)) continue;
        state->pairs.fetch_add(1, std::memory_order_relaxed);
        const std::uint64_t key = (std::uint64_t(i) << 32) | j;
        std::uint64_t seen = state->first.load(std::memory_order_relaxed);
        while (key < seen && !state->first.compare_exchange_weak(seen, key, std::memory_order_relaxed)) {}
    }
    state->callbacks.fetch_add(1, std::memory_order_acq_rel);
}

}  // namespace

Result<SelfIntersections> find_self_intersections(const Mesh& mesh, const std::vector<std::uint32_t>& merged) {
    if (Result<void> valid = validate_mesh(mesh, "self-intersection test"); !valid) return valid.error();
    CollideState state;
    state.mesh = &mesh;
    state.merged = &merged;
    state.bounds.resize(mesh.triangles.size());
    for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
        const glm::vec3 p[3] = {mesh.positions[mesh.triangles[t].x], mesh.positions[mesh.triangles[t].y],
                                mesh.positions[mesh.triangles[t].z]};
        const glm::vec3 lo = glm::min(p[0], glm::min(p[1], p[2])), hi = glm::max(p[0], glm::max(p[1], p[2]));
        state.bounds[t] = {lo.x, lo.y, lo.z, hi.x, hi.y, hi.z};
    }
    RTCDevice device = new_embree_device();
    if (!device) return Error{"self-intersection test: cannot create an Embree device"};
    RTCScene scene = rtcNewScene(device);
    // rtcCollide takes user geometry only: the primitives are the triangles' bounding boxes.
    RTCGeometry geometry = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_USER);
    rtcSetGeometryUserPrimitiveCount(geometry, unsigned(mesh.triangles.size()));
    rtcSetGeometryUserData(geometry, &state);
    rtcSetGeometryBoundsFunction(geometry, triangle_bounds, nullptr);
    rtcCommitGeometry(geometry);
    rtcAttachGeometry(scene, geometry);
    rtcReleaseGeometry(geometry);
    rtcSetSceneBuildQuality(scene, RTC_BUILD_QUALITY_LOW);
    state.published.store(true, std::memory_order_release);
    rtcCommitScene(scene);
    rtcCollide(scene, scene, collide, &state);
    (void)state.callbacks.load(std::memory_order_acquire);
    const RTCError error = rtcGetDeviceError(device);
    rtcReleaseScene(scene);
    rtcReleaseDevice(device);
    if (error != RTC_ERROR_NONE)
        return Error{std::string("self-intersection test: Embree failed (") + embree_error_name(error) + ")"};
    SelfIntersections out;
    out.pairs = state.pairs.load();
    if (out.pairs > 0) {
        out.first_a = std::size_t(state.first.load() >> 32);
        out.first_b = std::size_t(state.first.load() & 0xffffffffu);
    }
    return out;
}

}  // namespace vkadf
