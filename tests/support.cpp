#include "support.h"

#include <filesystem>

#include <gtest/gtest.h>

namespace vkadf::test {

std::string shared_dir() { return VKADF_SHARED_DIR; }
std::string shared_mesh(const std::string& name) { return shared_dir() + "/meshes/" + name + ".glb"; }
std::string sample_mesh() { return std::string(VKADF_SOURCE_DIR) + "/samples/bunny.glb"; }
bool has_shared() { return std::filesystem::exists(shared_dir() + "/meshes"); }

Adf build_mesh_adf(const std::string& path, const BuildParams& params, std::unique_ptr<DistanceOracle>* keep) {
    auto mesh = load_gltf(path);
    EXPECT_TRUE(mesh.ok()) << mesh.message();
    if (!mesh) return {};
    auto oracle = DistanceOracle::create(mesh.value());
    EXPECT_TRUE(oracle.ok()) << oracle.message();
    if (!oracle) return {};
    auto adf = build_adf(*oracle.value(), params);
    EXPECT_TRUE(adf.ok()) << adf.message();
    if (keep) *keep = std::move(oracle.value());
    return adf ? std::move(adf.value()) : Adf{};
}

std::string temp_dir() {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    std::string name = info ? std::string(info->test_suite_name()) + "." + info->name() : "vkadf";
    auto dir = std::filesystem::temp_directory_path() / ("vkadf-test-" + name);
    std::filesystem::remove_all(dir);
    std::filesystem::create_directories(dir);
    return dir.string();
}

std::unique_ptr<Context> validated_context() {
    ContextCreateInfo info;
    info.validation = true;
    auto context = Context::create(info);
    if (!context) {
        ADD_FAILURE() << "cannot create a validated Vulkan context: " << context.message();
        return nullptr;
    }
    return std::move(context.value());
}

void expect_validation_clean(const Context& context) {
    EXPECT_EQ(context.validation_message_count(), 0u);
    for (const auto& message : context.validation_messages()) ADD_FAILURE() << message;
}

}  // namespace vkadf::test
