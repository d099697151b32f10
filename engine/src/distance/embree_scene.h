// A committed Embree scene holding one triangle geometry: the BVH behind both the distance
// oracle (rtcPointQuery) and the exact ray caster (rtcIntersect1). Move-only RAII.
#pragma once

#include <cmath>
#include <cstring>
#include <string>
#include <utility>

#include <embree3/rtcore.h>

#include "vkadf/mesh.h"
#include "vkadf/result.h"

namespace vkadf {

inline const char* embree_error_name(RTCError error) {
    switch (error) {
        case RTC_ERROR_NONE: return "no error";
        case RTC_ERROR_INVALID_ARGUMENT: return "invalid argument";
        case RTC_ERROR_INVALID_OPERATION: return "invalid operation";
        case RTC_ERROR_OUT_OF_MEMORY: return "out of memory";
        case RTC_ERROR_UNSUPPORTED_CPU: return "unsupported CPU";
        case RTC_ERROR_CANCELLED: return "cancelled";
        default: return "unknown error";
    }
}

// Checks what Embree would otherwise silently drop or read out of bounds.
inline Result<void> validate_mesh(const Mesh& mesh, const char* who) {
    const std::string name = mesh.source.empty() ? std::string("mesh") : "mesh '" + mesh.source + "'";
    if (mesh.triangles.empty()) return Error{std::string(who) + ": " + name + " has no triangles"};
    for (std::size_t i = 0; i < mesh.positions.size(); ++i) {
        const glm::vec3& p = mesh.positions[i];
        if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z))
            return Error{std::string(who) + ": " + name + " position " + std::to_string(i) + " is not finite"};
    }
    for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
        const glm::uvec3& tri = mesh.triangles[t];
        if (tri.x >= mesh.positions.size() || tri.y >= mesh.positions.size() || tri.z >= mesh.positions.size())
            return Error{std::string(who) + ": " + name + " triangle " + std::to_string(t) +
                         " has a vertex index out of range (" + std::to_string(mesh.positions.size()) + " positions)"};
    }
    return success();
}

// The fuzz build pins Embree to one ISA and one thread (fuzz/CMakeLists.txt): Embree's BVH, and
// so the number of callbacks into the instrumented distance code, differs between SSE, AVX2 and
// AVX-512, and scripts/fuzz.sh --ci must explore the same inputs on every machine.
#ifndef VKADF_EMBREE_DEVICE_CONFIG
#define VKADF_EMBREE_DEVICE_CONFIG nullptr
#endif
inline RTCDevice new_embree_device() { return rtcNewDevice(VKADF_EMBREE_DEVICE_CONFIG); }

static_assert(sizeof(glm::vec3) == 12 && sizeof(glm::uvec3) == 12, "Embree reads packed float3/uint3");

class EmbreeScene {
public:
    EmbreeScene() = default;
    EmbreeScene(const EmbreeScene&) = delete;
    EmbreeScene& operator=(const EmbreeScene&) = delete;
    EmbreeScene(EmbreeScene&& other) noexcept { *this = std::move(other); }
    EmbreeScene& operator=(EmbreeScene&& other) noexcept {
        std::swap(device_, other.device_);
        std::swap(scene_, other.scene_);
        return *this;
    }
    ~EmbreeScene() {
        if (scene_) rtcReleaseScene(scene_);
        if (device_) rtcReleaseDevice(device_);
    }

    // robust: Embree's watertight-ish mode that does not miss hits on shared edges (rays).
    static Result<EmbreeScene> create(const Mesh& mesh, bool robust, const char* who) {
        Result<void> valid = validate_mesh(mesh, who);
        if (!valid) return valid.error();
        EmbreeScene s;
        s.device_ = new_embree_device();
        if (!s.device_)
            return Error{std::string(who) + ": cannot create an Embree device (" +
                         embree_error_name(rtcGetDeviceError(nullptr)) + ")"};
        s.scene_ = rtcNewScene(s.device_);
        rtcSetSceneBuildQuality(s.scene_, RTC_BUILD_QUALITY_HIGH);
        if (robust) rtcSetSceneFlags(s.scene_, RTC_SCENE_FLAG_ROBUST);
        RTCGeometry geometry = rtcNewGeometry(s.device_, RTC_GEOMETRY_TYPE_TRIANGLE);
        // rtcSetNewGeometryBuffer pads the allocation as Embree's SIMD loads require.
        auto* vertices = static_cast<float*>(rtcSetNewGeometryBuffer(
            geometry, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float), mesh.positions.size()));
        auto* indices = static_cast<unsigned*>(rtcSetNewGeometryBuffer(
            geometry, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(unsigned), mesh.triangles.size()));
        if (!vertices || !indices) {
            rtcReleaseGeometry(geometry);
            return Error{std::string(who) + ": Embree cannot allocate the mesh buffers (" +
                         embree_error_name(rtcGetDeviceError(s.device_)) + ")"};
        }
        std::memcpy(vertices, mesh.positions.data(), mesh.positions.size() * sizeof(glm::vec3));
        std::memcpy(indices, mesh.triangles.data(), mesh.triangles.size() * sizeof(glm::uvec3));
        rtcCommitGeometry(geometry);
        rtcAttachGeometry(s.scene_, geometry);
        rtcReleaseGeometry(geometry);
        rtcCommitScene(s.scene_);
        const RTCError error = rtcGetDeviceError(s.device_);
        if (error != RTC_ERROR_NONE)
            return Error{std::string(who) + ": Embree cannot build the BVH (" + embree_error_name(error) + ")"};
        return s;
    }

    RTCScene scene() const { return scene_; }

private:
    RTCDevice device_ = nullptr;
    RTCScene scene_ = nullptr;
};

}  // namespace vkadf
