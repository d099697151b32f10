#include "support.h"

#include <cstdlib>
#include <filesystem>
#include <sstream>

#include "shaders/layout.h"

namespace vkadf::test {

std::string shared_dir() {
    const char* env = std::getenv("VKADF_SHARED_DIR");
    return env && *env ? env : VKADF_SHARED_DIR;
}
std::string shared_mesh(const std::string& name) { return shared_dir() + "/meshes/" + name + ".glb"; }
std::string sample_mesh() { return std::string(VKADF_SOURCE_DIR) + "/samples/bunny.glb"; }
std::string mesh_path(const std::string& name) { return name == "bunny" ? sample_mesh() : shared_mesh(name); }
bool has_shared() { return std::filesystem::exists(shared_dir() + "/meshes"); }
bool in_ci() {
    const char* ci = std::getenv("CI");
    return ci && (std::string(ci) == "true" || std::string(ci) == "1");
}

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

void for_each_leaf(const Adf& adf, const std::function<void(const LeafVisit&)>& visit) {
    if (adf.nodes.empty()) return;
    struct Item {
        std::uint32_t node;
        int level;
        glm::uvec3 cell;
    };
    std::vector<Item> stack{{0u, 0, glm::uvec3(0u)}};
    while (!stack.empty()) {
        const Item item = stack.back();
        stack.pop_back();
        const std::uint32_t word = adf.nodes[item.node];
        if (layout::file_node_type(word) != layout::FILE_NODE_INTERNAL) {
            visit({word, item.level, item.cell});
            continue;
        }
        for (std::uint32_t c = 0; c < 8; ++c)
            stack.push_back({layout::file_node_payload(word) + c, item.level + 1,
                             2u * item.cell + glm::uvec3(c & 1u, (c >> 1) & 1u, (c >> 2) & 1u)});
    }
}

std::string temp_dir() {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    std::string name = info ? std::string(info->test_suite_name()) + "." + info->name() : "vkadf";
    for (char& c : name)
        if (c == '/') c = '_';  // parameterized tests
    auto dir = std::filesystem::temp_directory_path() / ("vkadf-test-" + name);
    std::filesystem::remove_all(dir);
    std::filesystem::create_directories(dir);
    return dir.string();
}

// ---- Validation ---------------------------------------------------------------------------------

void MessageLog::add(const std::string& message) {
    std::lock_guard<std::mutex> lock(mutex_);
    messages_.push_back(message);
}
std::vector<std::string> MessageLog::messages() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return messages_;
}
std::size_t MessageLog::count_containing(const std::string& text) const {
    std::lock_guard<std::mutex> lock(mutex_);
    std::size_t n = 0;
    for (const std::string& m : messages_) n += m.find(text) != std::string::npos;
    return n;
}
std::size_t MessageLog::size() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return messages_.size();
}

namespace {

// The current test's log; each validated context's callback holds a reference, so the
// listener can tell whether one is still alive at the end of the test.
std::shared_ptr<MessageLog>& current_log() {
    static std::shared_ptr<MessageLog> log = std::make_shared<MessageLog>();
    return log;
}

class ValidationListener : public ::testing::EmptyTestEventListener {
    void OnTestStart(const ::testing::TestInfo&) override { current_log() = std::make_shared<MessageLog>(); }
    // Called after the test body and the fixture's destructor, before the result is printed.
    void OnTestEnd(const ::testing::TestInfo&) override {
        const std::shared_ptr<MessageLog> log = current_log();
        if (current_log().use_count() > 2)  // this copy and current_log() itself
            ADD_FAILURE() << "a context made by validated_info() outlived the test: its destroy-time "
                             "validation messages go unchecked";
        for (const std::string& m : log->messages()) ADD_FAILURE() << m;
    }
};

}  // namespace

MessageLog& test_log() { return *current_log(); }

ContextCreateInfo validated_info(std::shared_ptr<MessageLog> log) {
    if (!log) log = current_log();
    ContextCreateInfo info;
    info.validation = true;
    info.on_validation_message = [log](const std::string& m) { log->add(m); };
    return info;
}

Offscreen offscreen(Context& context, std::uint32_t width, std::uint32_t height) {
    Offscreen o;
    auto tracer = Tracer::create(context);
    EXPECT_TRUE(tracer) << tracer.message();
    if (!tracer) return o;
    o.tracer = std::move(tracer.value());
    auto renderer = OffscreenRenderer::create(context, *o.tracer, width, height);
    EXPECT_TRUE(renderer) << renderer.message();
    if (renderer) o.renderer = std::move(renderer.value());
    return o;
}

std::unique_ptr<Context> validated_context(const ContextCreateInfo& info) {
    EXPECT_TRUE(info.validation) << "validated_context() with validation off";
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

std::vector<std::string> validation_lines(const std::string& output) {
    std::vector<std::string> lines;
    std::istringstream in(output);
    for (std::string line; std::getline(in, line);)
        if (line.find("validation error:") != std::string::npos ||
            line.find("validation warning:") != std::string::npos)
            lines.push_back(line);
    return lines;
}

}  // namespace vkadf::test

// The tests' main: GoogleTest's, plus the end-of-test validation check (ValidationListener) and
// the validation layer's submit-time synchronization checks (hazards between command buffers
// and submits, not only inside one), which VkValidationFeaturesEXT cannot ask for in the 1.3.239
// layer: it reads them from VK_LAYER_ENABLES at vkCreateInstance. Set here, before any
// instance, for every context of the process and for the tools the tests run (they inherit it).
// test_context's positive controls show that both kinds of hazard are reported.
int main(int argc, char** argv) {
    const std::string submit = "VALIDATION_CHECK_ENABLE_SYNCHRONIZATION_VALIDATION_QUEUE_SUBMIT";
    const char* enables = std::getenv("VK_LAYER_ENABLES");
    std::string value = enables ? enables : "";
    if (value.find(submit) == std::string::npos) value += (value.empty() ? "" : ":") + submit;  // ':' on Linux
    setenv("VK_LAYER_ENABLES", value.c_str(), 1);
    ::testing::InitGoogleTest(&argc, argv);
    ::testing::UnitTest::GetInstance()->listeners().Append(new vkadf::test::ValidationListener);
    return RUN_ALL_TESTS();
}
