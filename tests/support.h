// Helpers shared by the tests: where the data is, and validated Vulkan contexts whose messages
// are checked after the contexts are gone.
#pragma once

#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "vkadf/adf.h"
#include "vkadf/build.h"
#include "vkadf/distance.h"
#include "vkadf/gpu.h"
#include "vkadf/mesh.h"
#include "vkadf/offscreen.h"
#include "vkadf/tracer.h"

namespace vkadf::test {

// ---- Data ---------------------------------------------------------------------------------------
// ../shared beside the checkout: the environment variable VKADF_SHARED_DIR if set, else the
// configure option of that name (tests/CMakeLists.txt).
std::string shared_dir();
std::string shared_mesh(const std::string& name);  // ../shared/meshes/NAME.glb
std::string sample_mesh();                         // samples/bunny.glb (../shared's bunny, byte for byte)
// The bundled sample for "bunny" (so that a clone without ../shared tests it too), else the
// shared mesh.
std::string mesh_path(const std::string& name);
std::string temp_dir();  // a fresh directory for this test
bool has_shared();
// Whether the environment says this is CI (CI=true or 1, as CI services set it): there, data
// a test needs must be present, and a test that cannot run fails instead of skipping.
bool in_ci();

// For a test that truly needs ../shared (other meshes, the reference samples): skips without
// it, with the reason, or fails under CI (in_ci()); scripts/test.sh also fails a CI run in which
// ctest reports any skipped test.
#define VKADF_REQUIRE_SHARED()                                                                           \
    do {                                                                                                 \
        if (!::vkadf::test::has_shared()) {                                                              \
            if (::vkadf::test::in_ci())                                                                  \
                FAIL() << "CI: " << ::vkadf::test::shared_dir() << " (../shared) is missing; this test " \
                       << "needs its meshes or reference samples";                                       \
            GTEST_SKIP() << ::vkadf::test::shared_dir() << " (../shared) is not present";                \
        }                                                                                                \
    } while (0)

// The ADF of a glTF file with an oracle of its own (failures are test failures); `keep`, when
// given, receives the oracle (and with it the mesh).
Adf build_mesh_adf(const std::string& path, const BuildParams& params, std::unique_ptr<DistanceOracle>* keep = nullptr);

// Every leaf of the octree (the reference layout of vkadf/adf.h): its node word, its level and
// its integer position at that level.
struct LeafVisit {
    std::uint32_t word;  // layout::file_node(type, payload) (shaders/layout.h)
    int level;
    glm::uvec3 cell;
};
void for_each_leaf(const Adf& adf, const std::function<void(const LeafVisit&)>& visit);

// ---- Validation ---------------------------------------------------------------------------------
// Messages of the validation layer, collected from any thread, kept after the context is gone.
class MessageLog {
public:
    void add(const std::string& message);
    std::vector<std::string> messages() const;
    std::size_t count_containing(const std::string& text) const;
    std::size_t size() const;

private:
    mutable std::mutex mutex_;
    std::vector<std::string> messages_;
};

// The current test's log. Every context made from validated_info() (and so validated_context())
// sends its messages there, and the test fails at its end if any arrived: the check runs after
// the test body and its fixture are destroyed, so messages at vkDestroyDevice/vkDestroyInstance
// (objects left behind, say) count too. A context that outlives its test fails it as well (its
// destroy-time messages would go unchecked). Installed by main() (support.cpp), which also
// turns on the validation layer's submit-time synchronization checks for every context of the
// process and of the tools it runs (VK_LAYER_ENABLES, see support.cpp).
MessageLog& test_log();

// Validation (with synchronization validation) on; messages into `log`, or into test_log()
// when none is given. Fill in the rest (allocator, extensions) as needed.
ContextCreateInfo validated_info(std::shared_ptr<MessageLog> log = nullptr);
std::unique_ptr<Context> validated_context(const ContextCreateInfo& info = validated_info());
// For checks before the end of a test (the end-of-test check covers the whole test anyway).
void expect_validation_clean(const Context& context);

// A tracer and an offscreen renderer of width x height on `context`, the set-up of most GPU
// tests (failures are test failures: check `renderer` before using it). Members go in reverse:
// the renderer before the tracer it uses.
struct Offscreen {
    std::unique_ptr<Tracer> tracer;
    std::unique_ptr<OffscreenRenderer> renderer;
};
Offscreen offscreen(Context& context, std::uint32_t width, std::uint32_t height);

// The validation messages a tool run left in its stderr (the CLI and the samples print every
// message there as "validation error: ..." / "validation warning: ...", at teardown too).
std::vector<std::string> validation_lines(const std::string& output);

}  // namespace vkadf::test
