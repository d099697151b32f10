// vkadf-viewer: a GLFW window that sphere-traces an ADF every frame.
//
// The viewer embeds vkadf the way a host renderer would: it owns the window, the swapchain and
// the images the tracer writes; each frame it records Tracer::record into its own command
// buffer, then blits the colour image into the acquired swapchain image and presents it.
// With --frames N it renders N frames and exits (with --screenshot it first reads back what it
// presented last): that is how the tests drive it under Xvfb. Built with Dear ImGui, a panel
// (panel.h) is drawn over the traced frame by a render pass after the copy (overlay.h), unless
// --no-ui.
#include <algorithm>
#include <array>
#include <cctype>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#define GLFW_INCLUDE_VULKAN
#include <GLFW/glfw3.h>

#include "common/options.h"
#include "gpu/resources.h"
#include "shaders/layout.h"
#include "swapchain.h"
#include "vkadf/adf.h"
#include "vkadf/build.h"
#include "vkadf/camera.h"
#include "vkadf/distance.h"
#include "vkadf/gpu.h"
#include "vkadf/image.h"
#include "vkadf/mesh.h"
#include "vkadf/scene.h"
#include "vkadf/tracer.h"

#if VKADF_VIEWER_UI
#include <imgui.h>

#include "overlay.h"
#include "panel.h"
#endif

namespace viewer {
namespace {

using namespace vkadf;

constexpr int kFramesInFlight = 2;
#if VKADF_VIEWER_UI
constexpr bool kHasUi = true;
#else
constexpr bool kHasUi = false;
#endif
constexpr std::size_t kFrameHistory = 120;  // frame times the panel plots
// Multiplies the picked instance's colour (TraceInstance::colour), so that it stands out.
constexpr glm::vec3 kHighlight{1.0f, 0.45f, 0.15f};

struct Options {
    std::string input;
    glm::ivec2 size{640, 480};  // of the window
    options::CameraOptions camera;
    std::optional<Mode> mode;  // given: the mode to start in, which an .adf must hold
    options::MeshBuild build;
    int frames = 0;  // 0: until the window closes
    std::string screenshot;
    bool validation = false;
    bool ui = true;                            // the Dear ImGui panel, where the viewer was built with it
    std::optional<vkadf::CornerPath> corners;  // unset: the device's choice
    // --events: scripted input, so tests reach the key and resize paths without a person.
    struct Event {
        int frame = 0;
        int key = 0;  // a GLFW key, or 0 for a resize
        int width = 0, height = 0;
        int pick_x = -1, pick_y = -1;  // a click at this pixel (picking)
    };
    std::vector<Event> events;
};

Result<std::vector<Options::Event>> parse_events(const std::string& text) {
    std::vector<Options::Event> events;
    std::size_t start = 0;
    while (start <= text.size()) {
        const std::size_t comma = std::min(text.find(',', start), text.size());
        const std::string item = text.substr(start, comma - start);
        start = comma + 1;
        Options::Event e;
        char what[32] = {};
        int w = 0, h = 0;
        char x = 0;
        if (std::sscanf(item.c_str(), "%d:%31s", &e.frame, what) != 2 || e.frame < 0)
            return Error{"--events item '" + item + "' is not FRAME:EVENT"};
        if (std::sscanf(what, "%d%c%d", &w, &x, &h) == 3 && x == 'x' && w > 0 && h > 0) {
            e.width = w;
            e.height = h;
        } else if (std::sscanf(what, "pick@%d%c%d", &w, &x, &h) == 3 && x == 'x' && w >= 0 && h >= 0) {
            e.pick_x = w;
            e.pick_y = h;
        } else if (std::strlen(what) == 1 && std::strchr("123NLSVFnlsvf", what[0])) {
            e.key = std::toupper(static_cast<unsigned char>(what[0]));  // GLFW keys are ASCII here
        } else {
            return Error{"--events item '" + item +
                         "': the event is a key (1 2 3 N L S V F), a size WxH or a click pick@XxY"};
        }
        events.push_back(e);
    }
    return events;
}

int fail(const std::string& message) {
    std::fprintf(stderr, "vkadf-viewer: %s\n", message.c_str());
    return 1;
}

// Reads the command line into `o`; returns the exit status when there is nothing to run.
std::optional<int> parse_options(int argc, char** argv, Options& o) {
    CLI::App app;
    options::describe(app, "vkadf-viewer IN.glb|IN.adf|SCENE.adf [options]",
                      "Opens a window and sphere-traces the ADF (a mesh is built first) every frame.");
    app.footer(
        "keys: drag = rotate, scroll = zoom, right-drag = pan, F = frame the model,\n"
        "      1/2/3 = trilinear/pseudo-tricubic/tricubic, N/L/S/V = normals/level/steps/shaded view,\n"
        "      H/O = soft shadows/ambient occlusion on or off, P = screenshot (vkadf-screenshot-N.png),\n"
        "      Esc = quit; with the panel, a click (no drag) picks the instance under the cursor");
    app.option_defaults()->multi_option_policy(CLI::MultiOptionPolicy::TakeLast);
    app.add_option("input", o.input, "a .glb/.gltf mesh, an .adf file or a scene file (vkadf build --scene)")
        ->required();
    options::add_size_option(app, o.size);
    options::add_camera_options(app, o.camera);
    options::add_integer(app, "--frames", o.frames, 1, 1000000, "render N frames, then exit");
    app.add_option("--screenshot", o.screenshot, "with --frames: save the last presented frame")->type_name("OUT.png");
    options::add_validation_flag(app, o.validation, false);
    app.add_flag_callback(
        "--no-ui", [&o] { o.ui = false; },
        kHasUi ? "no Dear ImGui panel: only the traced frame is presented, as without the panel"
               : "(this build has no panel: Dear ImGui, libimgui-dev, was not found; the viewer always runs so)");
    options::add_corners_option(app, o.corners);
    options::add_parsed(app, "--events", o.events, parse_events,
                        "for tests: at frame F press key E (1, 2, 3, N, L, S, V, F),\n"
                        "resize the window (E = WxH) or click pixel X, Y to pick (E = pick@XxY)")
        ->type_name("F:E,...");
    options::add_build_options(app, o.build, "Build options, when IN is a mesh (an .adf shows its own mode)");
    if (std::optional<int> status = options::parse(app, argc, argv, "vkadf-viewer", 1)) return status;
    if (app.count("--mode")) o.mode = o.build.params.mode;
    if (!o.screenshot.empty() && o.frames == 0) return fail("--screenshot needs --frames N (interactively, press P)");
    return std::nullopt;
}

// One ADF's build, for the panel's picked instance.
std::string adf_line(std::size_t index, const Adf& adf) {
    char line[160];
    std::snprintf(line, sizeof(line), "ADF %zu: %s, level %u, max error %.3g, %zu leaves", index, to_string(adf.mode),
                  adf.max_level, adf.max_error, adf.leaf_count());
    return line;
}

bool is_mesh_path(const std::string& path) {
    std::string ext = std::filesystem::path(path).extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return char(std::tolower(c)); });
    return ext == ".glb" || ext == ".gltf";
}

// The images one frame in flight writes, with their command buffer and sync objects.
struct FrameSlot {
    VkCommandBuffer cmd = VK_NULL_HANDLE;
    VkSemaphore acquired = VK_NULL_HANDLE;
    VkFence done = VK_NULL_HANDLE;
    VkQueryPool queries = VK_NULL_HANDLE;
    bool timed = false;  // queries hold this slot's last frame
    GpuImage colour, depth, normal, stats;
    GpuImage instance;  // with the panel: the hit instance's id per pixel (picking)
    HostBuffer pick;    // one texel of `instance`, copied when a click asked for it
    bool pick_pending = false;
    glm::ivec2 pick_pixel{0};
    TraceBinding binding;
};

class Viewer {
public:
    ~Viewer() { shutdown(); }
    int run(const Options& options);

private:
    Result<void> init_window_and_device();
    Result<void> load_input();
    Result<Mode> ensure_mode(Mode mode);  // builds/uploads on demand
    Result<void> create_frame_resources();
    Result<void> create_targets();  // per slot, at the swapchain size, bound to the current ADF
    void destroy_targets();
    Result<void> recreate_swapchain();
    Result<void> draw_frame(bool read_back, std::vector<std::uint8_t>* pixels);
    Camera camera() const;
    void handle_input();
    void update_title(double frame_ms);
    void read_pick(FrameSlot& slot);
    std::vector<TraceInstance> traced_instances() const;  // instances_, the picked one tinted
    void shutdown();
#if VKADF_VIEWER_UI
    void draw_ui();
    Overlay overlay_;
    PanelState panel_;
#endif

    // --corners, or the device's own choice.
    CornerPath corner_path() const { return options_.corners.value_or(preferred_corner_path(*context_)); }
    static void on_key(GLFWwindow* window, int key, int scancode, int action, int mods);
    static void on_scroll(GLFWwindow* window, double dx, double dy);

    Options options_;
    GLFWwindow* window_ = nullptr;
    bool glfw_ready_ = false;
    std::unique_ptr<Context> context_;
    VkSurfaceKHR surface_ = VK_NULL_HANDLE;
    Swapchain swapchain_;
    bool swapchain_dirty_ = false;
    VkCommandPool pool_ = VK_NULL_HANDLE;
    std::array<FrameSlot, kFramesInFlight> slots_;
    std::uint64_t frame_index_ = 0;
    HostBuffer readback_;
    std::unique_ptr<Tracer> tracer_;

    // The model: one GpuAdf per reconstruction built so far; the mesh kept for building more.
    std::optional<Mesh> mesh_;
    std::unique_ptr<DistanceOracle> oracle_;
    std::map<Mode, GpuAdf> adfs_;
    // A scene file's instances of its ADFs (all in the one GpuAdf of its mode); empty for one ADF.
    std::vector<TraceInstance> instances_;
    // What the panel tells about a picked instance: its name, and its ADF's build.
    std::vector<std::string> instance_names_;
    std::map<Mode, std::vector<std::string>> adf_lines_;  // one per ADF of that mode's upload
    Mode mode_ = Mode::pseudo_tricubic;
    glm::vec3 bbox_min_{0.0f}, bbox_max_{0.0f};

    // Interaction.
    Orbit orbit_;
    glm::vec3 pan_{0.0f};
    TraceOptions trace_;
    double last_x_ = 0.0, last_y_ = 0.0;
    std::optional<Mode> wanted_mode_;
    bool want_screenshot_ = false;
    int screenshots_ = 0;
    bool ui_ = false;  // the panel is drawn (built with Dear ImGui, and no --no-ui)
    bool overlay_recorded_ = false;
    std::optional<glm::ivec2> pick_request_;  // a click's pixel, to copy in the next frame
    std::optional<std::uint32_t> picked_;     // the id found there (INSTANCE_MISS: none)
    glm::ivec2 pick_pixel_{0};
    bool left_was_down_ = false;
    glm::dvec2 press_at_{0.0}, dragged_{0.0};  // where the left button went down, how far it moved
    std::vector<float> frame_ms_;              // recent frame times, oldest first
    double title_ms_sum_ = 0.0;
    int title_frames_ = 0;
    std::chrono::steady_clock::time_point title_time_ = std::chrono::steady_clock::now();
};

Result<void> Viewer::init_window_and_device() {
    if (!glfwInit()) {
        const char* description = nullptr;
        glfwGetError(&description);
        return Error{std::string("no display: run under xvfb-run or set DISPLAY (glfwInit: ") +
                     (description ? description : "unknown error") + ")"};
    }
    glfw_ready_ = true;
    if (!glfwVulkanSupported())
        return Error{"no Vulkan loader or driver found by GLFW: install a Vulkan driver (e.g. mesa-vulkan-drivers)"};

    ContextCreateInfo info;
    std::uint32_t count = 0;
    const char** extensions = glfwGetRequiredInstanceExtensions(&count);
    if (!extensions) return Error{"GLFW knows no Vulkan surface extension for this display"};
    info.instance_extensions.assign(extensions, extensions + count);
    info.device_extensions.push_back(VK_KHR_SWAPCHAIN_EXTENSION_NAME);
    info.validation = options_.validation;
    if (info.validation)
        info.on_validation_message = [](const std::string& m) { std::fprintf(stderr, "validation: %s\n", m.c_str()); };
    auto context = Context::create(info);
    if (!context) return Error{"no Vulkan device: " + context.message()};
    context_ = std::move(context.value());

    glfwWindowHint(GLFW_CLIENT_API, GLFW_NO_API);
    glfwWindowHint(GLFW_RESIZABLE, GLFW_TRUE);
    window_ = glfwCreateWindow(options_.size.x, options_.size.y, "vkadf-viewer", nullptr, nullptr);
    if (!window_) {
        const char* description = nullptr;
        glfwGetError(&description);
        return Error{std::string("could not open a window: ") + (description ? description : "unknown error")};
    }
    glfwSetWindowUserPointer(window_, this);
    glfwSetKeyCallback(window_, on_key);
    glfwSetScrollCallback(window_, on_scroll);
    if (Result<void> s = vk_check(glfwCreateWindowSurface(context_->instance(), window_, nullptr, &surface_),
                                  "glfwCreateWindowSurface");
        !s)
        return s;
    VkBool32 supported = VK_FALSE;
    vkGetPhysicalDeviceSurfaceSupportKHR(context_->physical_device(), context_->queue_family(), surface_, &supported);
    if (!supported)
        return Error{"the device '" + context_->device_name() +
                     "' cannot present to this window from its queue family " +
                     std::to_string(context_->queue_family())};
    return success();
}

Result<void> Viewer::load_input() {
    const std::string& path = options_.input;
    if (is_mesh_path(path)) {
        auto mesh = load_gltf(path);
        if (!mesh) return mesh.error();
        mesh_ = std::move(mesh.value());
        auto oracle = DistanceOracle::create(*mesh_, options_.build.sign);
        if (!oracle) return oracle.error();
        oracle_ = std::move(oracle.value());
        bbox_min_ = mesh_->bbox_min;
        bbox_max_ = mesh_->bbox_max;
        auto mode = ensure_mode(options_.mode.value_or(Mode::pseudo_tricubic));
        if (!mode) return mode.error();
        mode_ = mode.value();
        return success();
    }
    if (is_scene_file(path)) {
        auto scene = load_scene(path);
        if (!scene) return scene.error();
        if (options_.mode && *options_.mode != scene->adfs[0].mode)
            return Error{"--mode " + std::string(to_string(*options_.mode)) + " does not match the scene '" + path +
                         "', whose ADFs are " + to_string(scene->adfs[0].mode)};
        auto gpu = upload_adfs(*context_, scene->adfs, corner_path());
        if (!gpu) return gpu.error();
        mode_ = scene->adfs[0].mode;
        adfs_[mode_] = gpu.value();
        for (const SceneInstance& i : scene->instances) {
            instances_.push_back({i.adf, i.transform, i.id, i.colour});
            instance_names_.push_back(i.name);
        }
        for (std::size_t a = 0; a < scene->adfs.size(); ++a) adf_lines_[mode_].push_back(adf_line(a, scene->adfs[a]));
        if (Result<void> s = tracer_->prepare(trace_kind(adfs_[mode_], VK_FORMAT_R8G8B8A8_UNORM, true)); !s) return s;
        bbox_min_ = scene->bbox_min;
        bbox_max_ = scene->bbox_max;
        return success();
    }
    auto adf = load_adf(path);
    if (!adf) return adf.error();
    if (options_.mode && *options_.mode != adf->mode)
        return Error{"--mode " + std::string(to_string(*options_.mode)) + " does not match '" + path +
                     "', which holds a " + to_string(adf->mode) + " ADF (give the mesh to build other modes)"};
    auto gpu = upload_adf(*context_, adf.value(), corner_path());
    if (!gpu) return gpu.error();
    mode_ = adf->mode;
    adfs_[mode_] = gpu.value();
    adf_lines_[mode_] = {adf_line(0, adf.value())};
    // H and O switch shadows and occlusion on in the frame loop, which must not compile.
    if (Result<void> s = tracer_->prepare(trace_kind(adfs_[mode_], VK_FORMAT_R8G8B8A8_UNORM, true)); !s) return s;
    bbox_min_ = adf->bbox_min;
    bbox_max_ = adf->bbox_max;
    return success();
}

Result<Mode> Viewer::ensure_mode(Mode mode) {
    if (adfs_.count(mode)) return mode;
    if (!oracle_)
        return Error{std::string("this .adf holds only ") + to_string(mode_) + "; open the mesh to switch modes"};
    BuildParams params = options_.build.params;
    params.mode = mode;
    params.progress = [mode](const BuildProgress& p) {
        std::printf("\rbuilding %s ADF: level %d, %zu cells (%.1f s)   ", to_string(mode), p.level, p.cells_so_far,
                    p.seconds);
        std::fflush(stdout);
    };
    BuildStats stats;
    auto adf = build_adf(*oracle_, params, &stats);
    std::printf("\n");
    if (!adf) return adf.error();
    std::printf("built %s ADF: %zu leaves, %zu corners, %.1f MiB, %.2f s\n", to_string(mode), stats.leaves,
                stats.corners, double(stats.bytes) / (1024.0 * 1024.0), stats.seconds);
    std::fflush(stdout);
    auto gpu = upload_adf(*context_, adf.value(), corner_path());
    if (!gpu) return gpu.error();
    adfs_[mode] = gpu.value();
    adf_lines_[mode] = {adf_line(0, adf.value())};
    if (Result<void> s = tracer_->prepare(trace_kind(adfs_[mode], VK_FORMAT_R8G8B8A8_UNORM, true)); !s)
        return s.error();
    return mode;
}

Result<void> Viewer::create_frame_resources() {
    VkDevice device = context_->device();
    VkCommandPoolCreateInfo pool{};
    pool.sType = VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO;
    pool.flags = VK_COMMAND_POOL_CREATE_RESET_COMMAND_BUFFER_BIT;
    pool.queueFamilyIndex = context_->queue_family();
    if (Result<void> s =
            vk_check(vkCreateCommandPool(device, &pool, context_->allocator(), &pool_), "vkCreateCommandPool");
        !s)
        return s;
    for (FrameSlot& slot : slots_) {
        VkCommandBufferAllocateInfo alloc{};
        alloc.sType = VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO;
        alloc.commandPool = pool_;
        alloc.level = VK_COMMAND_BUFFER_LEVEL_PRIMARY;
        alloc.commandBufferCount = 1;
        if (Result<void> s = vk_check(vkAllocateCommandBuffers(device, &alloc, &slot.cmd), "vkAllocateCommandBuffers");
            !s)
            return s;
        VkSemaphoreCreateInfo si{};
        si.sType = VK_STRUCTURE_TYPE_SEMAPHORE_CREATE_INFO;
        if (Result<void> s = vk_check(vkCreateSemaphore(device, &si, context_->allocator(), &slot.acquired),
                                      "vkCreateSemaphore (image acquired)");
            !s)
            return s;
        VkFenceCreateInfo fi{};
        fi.sType = VK_STRUCTURE_TYPE_FENCE_CREATE_INFO;
        fi.flags = VK_FENCE_CREATE_SIGNALED_BIT;  // the first wait returns at once
        if (Result<void> s = vk_check(vkCreateFence(device, &fi, context_->allocator(), &slot.done), "vkCreateFence");
            !s)
            return s;
        if (context_->timestamp_valid_bits() > 0) {
            VkQueryPoolCreateInfo qi{};
            qi.sType = VK_STRUCTURE_TYPE_QUERY_POOL_CREATE_INFO;
            qi.queryType = VK_QUERY_TYPE_TIMESTAMP;
            qi.queryCount = 2;
            if (Result<void> s =
                    vk_check(vkCreateQueryPool(device, &qi, context_->allocator(), &slot.queries), "vkCreateQueryPool");
                !s)
                return s;
        }
    }
    return success();
}

Result<void> Viewer::create_targets() {
    const VkExtent3D extent{swapchain_.extent.width, swapchain_.extent.height, 1};
    const GpuAdf& adf = adfs_.at(mode_);
    for (FrameSlot& slot : slots_) {
        struct Target {
            GpuImage* image;
            VkFormat format;
            VkImageUsageFlags usage;
            const char* what;
        };
        for (const Target& t :
             {Target{&slot.colour, VK_FORMAT_R8G8B8A8_UNORM,
                     VK_IMAGE_USAGE_STORAGE_BIT | VK_IMAGE_USAGE_TRANSFER_SRC_BIT, "colour image"},
              Target{&slot.depth, VK_FORMAT_R32_SFLOAT, VK_IMAGE_USAGE_STORAGE_BIT, "depth image"},
              Target{&slot.normal, VK_FORMAT_R32G32B32A32_SFLOAT, VK_IMAGE_USAGE_STORAGE_BIT, "normal image"},
              Target{&slot.stats, VK_FORMAT_R32_UINT, VK_IMAGE_USAGE_STORAGE_BIT, "statistics image"},
              Target{&slot.instance, VK_FORMAT_R32_UINT, VK_IMAGE_USAGE_STORAGE_BIT | VK_IMAGE_USAGE_TRANSFER_SRC_BIT,
                     "instance image"}}) {
            if (t.image == &slot.instance && !ui_) continue;  // only the panel picks
            auto image = create_image(*context_, VK_IMAGE_TYPE_2D, t.format, extent, t.usage, t.what);
            if (!image) return image.error();
            *t.image = image.value();
        }
        TraceTargets targets;
        targets.width = extent.width;
        targets.height = extent.height;
        targets.colour = {slot.colour.view, slot.colour.format};
        targets.depth = {slot.depth.view, slot.depth.format};
        targets.normal = {slot.normal.view, slot.normal.format};
        targets.stats = {slot.stats.view, slot.stats.format};
        if (ui_) {
            targets.instance = {slot.instance.view, slot.instance.format};
            auto pick = create_host_buffer(*context_, sizeof(std::uint32_t), VK_BUFFER_USAGE_TRANSFER_DST_BIT,
                                           "picking buffer");
            if (!pick) return pick.error();
            slot.pick = pick.value();
        }
        auto binding = tracer_->bind(adf, targets, std::uint32_t(std::max<std::size_t>(instances_.size(), 1)));
        if (!binding) return binding.error();
        slot.binding = binding.value();
    }
    // A read-back buffer for screenshots of the swapchain image (4 bytes per texel).
    destroy_host_buffer(*context_, readback_);
    auto buffer = create_host_buffer(*context_, VkDeviceSize(extent.width) * extent.height * 4,
                                     VK_BUFFER_USAGE_TRANSFER_DST_BIT, "screenshot buffer");
    if (!buffer) return buffer.error();
    readback_ = buffer.value();
    return success();
}

void Viewer::destroy_targets() {
    for (FrameSlot& slot : slots_) {
        if (slot.binding.set) tracer_->unbind(slot.binding);
        slot.binding = TraceBinding{};
        for (GpuImage* image : {&slot.colour, &slot.depth, &slot.normal, &slot.stats, &slot.instance})
            if (image->image) destroy_image(*context_, *image);
        destroy_host_buffer(*context_, slot.pick);
        slot.pick_pending = false;
    }
}

Result<void> Viewer::recreate_swapchain() {
    // Minimised: a 0x0 framebuffer has no swapchain; wait until the window is back.
    int width = 0, height = 0;
    glfwGetFramebufferSize(window_, &width, &height);
    while ((width == 0 || height == 0) && !glfwWindowShouldClose(window_)) {
        glfwWaitEvents();
        glfwGetFramebufferSize(window_, &width, &height);
    }
    if (width == 0 || height == 0) return success();  // closing
    vkDeviceWaitIdle(context_->device());
    destroy_targets();
#if VKADF_VIEWER_UI
    detach_overlay(*context_, overlay_);
#endif
    Swapchain fresh;
    Result<void> s = create_swapchain(*context_, surface_, {std::uint32_t(width), std::uint32_t(height)},
                                      swapchain_.handle, ui_, fresh);
    destroy_swapchain(*context_, swapchain_);
    if (!s) return s;
    swapchain_ = std::move(fresh);
    swapchain_dirty_ = false;
    if (ui_ && !swapchain_.attachable)
        return Error{
            "the window surface does not allow colour-attachment images, which the panel draws into: "
            "run with --no-ui"};
#if VKADF_VIEWER_UI
    if (ui_ && overlay_.render_pass)
        if (Result<void> a = attach_overlay(*context_, swapchain_, overlay_); !a) return a;
#endif
    if (swapchain_.format != VK_FORMAT_R8G8B8A8_UNORM) {
        // Different channel order: a blit converts, if the device can blit these formats.
        VkFormatProperties src{}, dst{};
        vkGetPhysicalDeviceFormatProperties(context_->physical_device(), VK_FORMAT_R8G8B8A8_UNORM, &src);
        vkGetPhysicalDeviceFormatProperties(context_->physical_device(), swapchain_.format, &dst);
        if (!(src.optimalTilingFeatures & VK_FORMAT_FEATURE_BLIT_SRC_BIT) ||
            !(dst.optimalTilingFeatures & VK_FORMAT_FEATURE_BLIT_DST_BIT))
            return Error{"the device cannot blit R8G8B8A8_UNORM into the swapchain's format"};
    }
    for (FrameSlot& slot : slots_) slot.timed = false;
    return create_targets();
}

Camera Viewer::camera() const {
    Camera c = orbit_camera(orbit_, bbox_min_, bbox_max_, float(options_.camera.fov));
    c.eye += pan_;
    c.target += pan_;
    return c;
}

// Whether the panel takes the mouse or the keyboard (the cursor is over it, a widget is active):
// then the model does not turn, zoom or pick.
bool ui_wants_mouse(bool ui) {
#if VKADF_VIEWER_UI
    return ui && ImGui::GetIO().WantCaptureMouse;
#else
    return ui && false;
#endif
}
bool ui_wants_keyboard(bool ui) {
#if VKADF_VIEWER_UI
    return ui && ImGui::GetIO().WantCaptureKeyboard;
#else
    return ui && false;
#endif
}

void Viewer::on_key(GLFWwindow* window, int key, int, int action, int) {
    if (action != GLFW_PRESS) return;
    auto* v = static_cast<Viewer*>(glfwGetWindowUserPointer(window));
    if (ui_wants_keyboard(v->ui_)) return;
    switch (key) {
        case GLFW_KEY_1: v->wanted_mode_ = Mode::trilinear; break;
        case GLFW_KEY_2: v->wanted_mode_ = Mode::pseudo_tricubic; break;
        case GLFW_KEY_3: v->wanted_mode_ = Mode::tricubic; break;
        case GLFW_KEY_N: v->trace_.view = View::normals; break;
        case GLFW_KEY_L: v->trace_.view = View::level_heatmap; break;
        case GLFW_KEY_S: v->trace_.view = View::steps_heatmap; break;
        case GLFW_KEY_V: v->trace_.view = View::shaded; break;
        case GLFW_KEY_A: v->trace_.view = View::occlusion; break;
        case GLFW_KEY_W: v->trace_.view = View::shadow; break;
        case GLFW_KEY_H: v->trace_.soft_shadows = !v->trace_.soft_shadows; break;
        case GLFW_KEY_O: v->trace_.ambient_occlusion = !v->trace_.ambient_occlusion; break;
        case GLFW_KEY_F:
            v->orbit_ = v->options_.camera.orbit;
            v->pan_ = glm::vec3(0.0f);
            break;
        case GLFW_KEY_P: v->want_screenshot_ = true; break;
        case GLFW_KEY_ESCAPE: glfwSetWindowShouldClose(window, GLFW_TRUE); break;
        default: break;
    }
}

void Viewer::on_scroll(GLFWwindow* window, double, double dy) {
    auto* v = static_cast<Viewer*>(glfwGetWindowUserPointer(window));
    if (ui_wants_mouse(v->ui_)) return;
    v->orbit_.distance = std::clamp(v->orbit_.distance * float(std::pow(0.9, dy)), 0.05f, 50.0f);
}

void Viewer::handle_input() {
    double x = 0.0, y = 0.0;
    glfwGetCursorPos(window_, &x, &y);
    const double dx = x - last_x_, dy = y - last_y_;
    last_x_ = x;
    last_y_ = y;
    const bool left_down = glfwGetMouseButton(window_, GLFW_MOUSE_BUTTON_LEFT) == GLFW_PRESS;
    const bool over_panel = ui_wants_mouse(ui_);
    // A click that did not drag picks (with the panel): the pixel under the cursor, in
    // framebuffer pixels (which differ from window coordinates on scaled displays).
    if (ui_ && left_down && !left_was_down_) {
        press_at_ = {x, y};
        dragged_ = {0.0, 0.0};
    }
    if (left_down) dragged_ += glm::dvec2(std::abs(dx), std::abs(dy));
    if (ui_ && !left_down && left_was_down_ && !over_panel && dragged_.x + dragged_.y < 3.0) {
        int ww = 1, wh = 1, fw = 1, fh = 1;
        glfwGetWindowSize(window_, &ww, &wh);
        glfwGetFramebufferSize(window_, &fw, &fh);
        pick_request_ = glm::ivec2(int(press_at_.x * fw / std::max(ww, 1)), int(press_at_.y * fh / std::max(wh, 1)));
    }
    left_was_down_ = left_down;
    if (over_panel) return;
    if (left_down) {
        orbit_.azimuth_degrees -= float(dx) * 0.4f;
        orbit_.elevation_degrees = std::clamp(orbit_.elevation_degrees + float(dy) * 0.4f, -89.0f, 89.0f);
    }
    if (glfwGetMouseButton(window_, GLFW_MOUSE_BUTTON_RIGHT) == GLFW_PRESS) {
        // Move the target in the view plane so the model follows the cursor.
        const Camera c = camera();
        const RayFrame f = ray_frame(c, int(swapchain_.extent.width), int(swapchain_.extent.height));
        const float world_per_pixel =
            2.0f * glm::length(c.eye - c.target) * f.tan_half_fov / float(std::max(1u, swapchain_.extent.height));
        pan_ += (-float(dx) * f.right + float(dy) * f.up) * world_per_pixel;
    }
}

void Viewer::update_title(double frame_ms) {
    title_ms_sum_ += frame_ms;
    ++title_frames_;
    const auto now = std::chrono::steady_clock::now();
    if (now - title_time_ < std::chrono::milliseconds(250)) return;
    const double ms = title_ms_sum_ / title_frames_;
    const double rays = double(swapchain_.extent.width) * swapchain_.extent.height;
    static const char* kViews[] = {"shaded", "normals", "level heat map", "steps heat map", "occlusion", "shadow"};
    char title[256];
    std::snprintf(title, sizeof(title), "vkadf-viewer - %s - %s, %s - %.2f ms (%s), %.1f Mrays/s",
                  std::filesystem::path(options_.input).filename().string().c_str(), to_string(mode_),
                  kViews[std::uint32_t(trace_.view)], ms, slots_[0].queries ? "GPU" : "wall", rays / (ms * 1e3));
    glfwSetWindowTitle(window_, title);
    title_ms_sum_ = 0.0;
    title_frames_ = 0;
    title_time_ = now;
}

// A click's texel, copied by the slot's last frame (whose fence was just waited for).
void Viewer::read_pick(FrameSlot& slot) {
    if (!slot.pick_pending) return;
    slot.pick_pending = false;
    const std::uint32_t word = *static_cast<const std::uint32_t*>(slot.pick.mapped);
    const std::uint32_t id = layout::instance_target_id(word);
    picked_ = id;
    pick_pixel_ = slot.pick_pixel;
    if (id == layout::INSTANCE_MISS)
        std::printf("picked nothing at (%d, %d)\n", pick_pixel_.x, pick_pixel_.y);
    else
        std::printf("picked instance %u at (%d, %d), %u instances entered\n", id, pick_pixel_.x, pick_pixel_.y,
                    layout::instance_target_visits(word));
    std::fflush(stdout);
}

std::vector<TraceInstance> Viewer::traced_instances() const {
    bool tint = false;
#if VKADF_VIEWER_UI
    tint = ui_ && panel_.highlight && picked_ && *picked_ != layout::INSTANCE_MISS;
#endif
    if (!tint) return instances_;
    // One ADF: the one instance record() would make of it (the same image, bit for bit), tinted.
    if (instances_.empty()) return {TraceInstance{0, glm::dmat4(1.0), 0, kHighlight}};
    std::vector<TraceInstance> out = instances_;
    for (TraceInstance& i : out)
        if (i.id == *picked_) i.colour *= kHighlight;
    return out;
}

#if VKADF_VIEWER_UI
void Viewer::draw_ui() {
    begin_overlay_frame();
    panel_.mode = mode_;
    panel_.can_build_modes = oracle_ != nullptr;
    panel_.wanted_mode.reset();
    panel_.trace = &trace_;
    panel_.picking = slots_[0].instance.image != VK_NULL_HANDLE;
    panel_.picked.clear();
    if (!picked_) {
        panel_.picked.push_back("nothing picked yet");
    } else if (*picked_ == layout::INSTANCE_MISS) {
        panel_.picked.push_back("pixel (" + std::to_string(pick_pixel_.x) + ", " + std::to_string(pick_pixel_.y) +
                                "): no instance");
    } else {
        const std::uint32_t id = *picked_;
        panel_.picked.push_back("pixel (" + std::to_string(pick_pixel_.x) + ", " + std::to_string(pick_pixel_.y) +
                                "): instance " + std::to_string(id));
        const std::vector<std::string>& adfs = adf_lines_[mode_];
        if (instances_.empty()) {
            if (!adfs.empty()) panel_.picked.push_back(adfs[0]);
            panel_.picked.push_back("transform: identity (one ADF)");
        } else {
            for (std::size_t k = 0; k < instances_.size(); ++k) {
                const TraceInstance& i = instances_[k];
                if (i.id != id) continue;
                if (!instance_names_[k].empty()) panel_.picked.push_back("node '" + instance_names_[k] + "'");
                if (i.adf < adfs.size()) panel_.picked.push_back(adfs[i.adf]);
                panel_.picked.push_back("transform (rows):");
                for (int r = 0; r < 3; ++r) {
                    char row[128];
                    std::snprintf(row, sizeof(row), "  %8.4g %8.4g %8.4g %8.4g", i.transform[0][r], i.transform[1][r],
                                  i.transform[2][r], i.transform[3][r]);
                    panel_.picked.push_back(row);
                }
                break;
            }
        }
    }
    panel_.frame_ms = frame_ms_;
    panel_.clock = slots_[0].queries ? "GPU timestamps around the trace" : "CPU wall time per frame";
    draw_panel(panel_, float(swapchain_.extent.height));
    // Applied before the next frame, as the keys 1, 2 and 3 are.
    if (panel_.wanted_mode) wanted_mode_ = panel_.wanted_mode;
}
#endif

// One frame: trace into this slot's images, blit into the acquired swapchain image, present.
// read_back copies the swapchain image (what is presented) into `pixels` as RGBA8.
Result<void> Viewer::draw_frame(bool read_back, std::vector<std::uint8_t>* pixels) {
    VkDevice device = context_->device();
    FrameSlot& slot = slots_[frame_index_ % kFramesInFlight];
    const auto start = std::chrono::steady_clock::now();
    if (Result<void> s = vk_check(vkWaitForFences(device, 1, &slot.done, VK_TRUE, UINT64_MAX), "vkWaitForFences"); !s)
        return s;
    read_pick(slot);
    double frame_ms = -1.0;
    if (slot.timed) {
        std::uint64_t stamps[2] = {};
        if (vkGetQueryPoolResults(device, slot.queries, 0, 2, sizeof(stamps), stamps, sizeof(std::uint64_t),
                                  VK_QUERY_RESULT_64_BIT) == VK_SUCCESS) {
            const std::uint32_t bits = context_->timestamp_valid_bits();
            const std::uint64_t mask = bits >= 64 ? ~0ull : ((1ull << bits) - 1);
            frame_ms = double((stamps[1] - stamps[0]) & mask) * context_->properties().limits.timestampPeriod * 1e-6;
        }
    }

    std::uint32_t image_index = 0;
    VkResult acquired =
        vkAcquireNextImageKHR(device, swapchain_.handle, UINT64_MAX, slot.acquired, VK_NULL_HANDLE, &image_index);
    if (acquired == VK_ERROR_OUT_OF_DATE_KHR) return recreate_swapchain();  // this frame is skipped
    if (acquired == VK_SUBOPTIMAL_KHR)
        swapchain_dirty_ = true;  // still presentable: recreate after
    else if (Result<void> s = vk_check(acquired, "vkAcquireNextImageKHR"); !s)
        return s;
    if (read_back && !swapchain_.readable)
        return Error{"this surface's swapchain images cannot be read (no TRANSFER_SRC usage): no screenshot"};
    vkResetFences(device, 1, &slot.done);

    VkCommandBuffer cmd = slot.cmd;
    vkResetCommandBuffer(cmd, 0);
    VkCommandBufferBeginInfo begin{};
    begin.sType = VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO;
    begin.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
    vkBeginCommandBuffer(cmd, &begin);

    // Every target pixel is rewritten, so old contents are discarded; the source stages order
    // this frame after the slot's previous dispatch and blit.
    const ImageUse before{VK_IMAGE_LAYOUT_UNDEFINED,
                          VK_PIPELINE_STAGE_TRANSFER_BIT | VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, 0};
    for (GpuImage* image : {&slot.colour, &slot.depth, &slot.normal, &slot.stats, &slot.instance})
        if (image->image) image_barrier(cmd, image->image, before, kImageComputeStorageWrite);
    if (slot.queries) {
        vkCmdResetQueryPool(cmd, slot.queries, 0, 2);
        vkCmdWriteTimestamp(cmd, VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT, slot.queries, 0);
    }
    const std::vector<TraceInstance> traced = traced_instances();
    Result<void> recorded =
        traced.empty() ? tracer_->record(cmd, slot.binding, adfs_.at(mode_), camera(), trace_)
                       : tracer_->record(cmd, slot.binding, adfs_.at(mode_),
                                         trace_camera(camera(), swapchain_.extent.width, swapchain_.extent.height),
                                         trace_, traced);
    if (slot.queries) vkCmdWriteTimestamp(cmd, VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, slot.queries, 1);
    if (pick_request_ && slot.instance.image) {
        // The clicked texel of the instance target, read when this slot's fence is next waited for.
        const glm::ivec2 p = glm::clamp(*pick_request_, glm::ivec2(0),
                                        glm::ivec2(swapchain_.extent.width - 1, swapchain_.extent.height - 1));
        image_barrier(cmd, slot.instance.image, kImageComputeStorageWrite, kImageTransferSrc);
        VkBufferImageCopy copy{};
        copy.imageSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1};
        copy.imageOffset = {p.x, p.y, 0};
        copy.imageExtent = {1, 1, 1};
        vkCmdCopyImageToBuffer(cmd, slot.instance.image, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, slot.pick.buffer.buffer,
                               1, &copy);
        buffer_barrier(cmd, slot.pick.buffer.buffer, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_WRITE_BIT,
                       VK_PIPELINE_STAGE_HOST_BIT, VK_ACCESS_HOST_READ_BIT);
        slot.pick_pending = true;
        slot.pick_pixel = p;
        pick_request_.reset();
    }

    // Colour: compute write -> transfer read. Swapchain image: (acquire, waited for at the
    // transfer stage by the submit) -> transfer write; its old contents are not needed.
    image_barrier(cmd, slot.colour.image, kImageComputeStorageWrite, kImageTransferSrc);
    VkImage target = swapchain_.images[image_index];
    image_barrier(cmd, target, {VK_IMAGE_LAYOUT_UNDEFINED, VK_PIPELINE_STAGE_TRANSFER_BIT, 0}, kImageTransferDst);
    const VkExtent2D e = swapchain_.extent;
    if (swapchain_.format == VK_FORMAT_R8G8B8A8_UNORM) {
        VkImageCopy region{};
        region.srcSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1};
        region.dstSubresource = region.srcSubresource;
        region.extent = {e.width, e.height, 1};
        vkCmdCopyImage(cmd, slot.colour.image, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, target,
                       VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, 1, &region);
    } else {
        // Same size, so the blit only reorders channels (RGBA -> BGRA): no filtering happens.
        VkImageBlit region{};
        region.srcSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1};
        region.dstSubresource = region.srcSubresource;
        region.srcOffsets[1] = {std::int32_t(e.width), std::int32_t(e.height), 1};
        region.dstOffsets[1] = region.srcOffsets[1];
        vkCmdBlitImage(cmd, slot.colour.image, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, target,
                       VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, 1, &region, VK_FILTER_NEAREST);
    }
    ImageUse written = kImageTransferDst;
#if VKADF_VIEWER_UI
    if (ui_) {
        // The panel over the copied frame: transfer write -> colour-attachment read and write
        // (LOAD reads what the copy wrote), then the render pass, which leaves the layout as is.
        const ImageUse attachment{VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL,
                                  VK_PIPELINE_STAGE_COLOR_ATTACHMENT_OUTPUT_BIT,
                                  VK_ACCESS_COLOR_ATTACHMENT_READ_BIT | VK_ACCESS_COLOR_ATTACHMENT_WRITE_BIT};
        image_barrier(cmd, target, kImageTransferDst, attachment);
        record_overlay(cmd, overlay_, image_index, e);
        overlay_recorded_ = true;
        written = attachment;
    }
#endif
    const ImageUse present{VK_IMAGE_LAYOUT_PRESENT_SRC_KHR, VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, 0};
    if (read_back) {
        image_barrier(cmd, target, written, kImageTransferSrc);
        VkBufferImageCopy copy{};
        copy.imageSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1};
        copy.imageExtent = {e.width, e.height, 1};
        vkCmdCopyImageToBuffer(cmd, target, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, readback_.buffer.buffer, 1, &copy);
        buffer_barrier(cmd, readback_.buffer.buffer, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_WRITE_BIT,
                       VK_PIPELINE_STAGE_HOST_BIT, VK_ACCESS_HOST_READ_BIT);
        image_barrier(cmd, target, kImageTransferSrc, present);
    } else {
        image_barrier(cmd, target, written, present);
    }
    if (Result<void> s = vk_check(vkEndCommandBuffer(cmd), "vkEndCommandBuffer"); !s) return s;
    if (!recorded) return recorded;  // after End, so the command buffer is not left recording

    const VkPipelineStageFlags wait_stage = VK_PIPELINE_STAGE_TRANSFER_BIT;
    VkSubmitInfo submit{};
    submit.sType = VK_STRUCTURE_TYPE_SUBMIT_INFO;
    submit.waitSemaphoreCount = 1;
    submit.pWaitSemaphores = &slot.acquired;
    submit.pWaitDstStageMask = &wait_stage;
    submit.commandBufferCount = 1;
    submit.pCommandBuffers = &cmd;
    submit.signalSemaphoreCount = 1;
    submit.pSignalSemaphores = &swapchain_.render_finished[image_index];
    if (Result<void> s = vk_check(vkQueueSubmit(context_->queue(), 1, &submit, slot.done), "vkQueueSubmit"); !s)
        return s;
    slot.timed = slot.queries != VK_NULL_HANDLE;
    ++frame_index_;

    VkPresentInfoKHR info{};
    info.sType = VK_STRUCTURE_TYPE_PRESENT_INFO_KHR;
    info.waitSemaphoreCount = 1;
    info.pWaitSemaphores = &swapchain_.render_finished[image_index];
    info.swapchainCount = 1;
    info.pSwapchains = &swapchain_.handle;
    info.pImageIndices = &image_index;
    const VkResult presented = vkQueuePresentKHR(context_->queue(), &info);

    if (read_back) {
        if (Result<void> s = vk_check(vkWaitForFences(device, 1, &slot.done, VK_TRUE, UINT64_MAX), "vkWaitForFences");
            !s)
            return s;
        const std::size_t count = std::size_t(e.width) * e.height;
        const auto* src = static_cast<const std::uint8_t*>(readback_.mapped);
        pixels->assign(src, src + count * 4);
        if (swapchain_.format == VK_FORMAT_B8G8R8A8_UNORM)
            for (std::size_t i = 0; i < count; ++i) std::swap((*pixels)[4 * i], (*pixels)[4 * i + 2]);
    }
    if (frame_ms < 0.0)  // no timestamps (yet): the host's time for the frame
        frame_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    update_title(frame_ms);
    frame_ms_.push_back(float(frame_ms));
    if (frame_ms_.size() > kFrameHistory) frame_ms_.erase(frame_ms_.begin());

    if (presented == VK_ERROR_OUT_OF_DATE_KHR || presented == VK_SUBOPTIMAL_KHR || swapchain_dirty_)
        return recreate_swapchain();
    return vk_check(presented, "vkQueuePresentKHR");
}

int Viewer::run(const Options& options) {
    options_ = options;
    orbit_ = options.camera.orbit;
    trace_.stats = true;  // the steps heat map needs it; the same options as `vkadf render`
    ui_ = options.ui && kHasUi;
    trace_.instance = ui_;  // picking reads the instance target
    if (Result<void> s = init_window_and_device(); !s) return fail(s.message());
    auto tracer = Tracer::create(*context_);
    if (!tracer) return fail(tracer.message());
    tracer_ = std::move(tracer.value());
    if (Result<void> s = load_input(); !s) return fail(s.message());
    if (Result<void> s = create_frame_resources(); !s) return fail(s.message());
    if (Result<void> s = recreate_swapchain(); !s) return fail(s.message());
#if VKADF_VIEWER_UI
    // After the viewer's own GLFW callbacks, which ImGui's then chain to.
    if (ui_)
        if (Result<void> s = create_overlay(*context_, window_, swapchain_, pool_, overlay_); !s)
            return fail(s.message());
#endif
    glfwGetCursorPos(window_, &last_x_, &last_y_);

    for (int frame = 0; !glfwWindowShouldClose(window_); ++frame) {
        if (options_.frames > 0 && frame >= options_.frames) break;
        glfwPollEvents();
        for (const Options::Event& e : options_.events) {
            if (e.frame != frame) continue;
            if (e.key)
                on_key(window_, e.key, 0, GLFW_PRESS, 0);
            else if (e.pick_x >= 0)
                pick_request_ = glm::ivec2(e.pick_x, e.pick_y);
            else
                glfwSetWindowSize(window_, e.width, e.height);
        }
        handle_input();
        // A resize is caught here even when the driver still reports the old swapchain as fine.
        int width = 0, height = 0;
        glfwGetFramebufferSize(window_, &width, &height);
        if (swapchain_.handle &&
            (std::uint32_t(width) != swapchain_.extent.width || std::uint32_t(height) != swapchain_.extent.height))
            if (Result<void> s = recreate_swapchain(); !s) return fail(s.message());
        if (wanted_mode_ && *wanted_mode_ != mode_) {
            const Mode wanted = *wanted_mode_;
            vkDeviceWaitIdle(context_->device());  // the bindings are in use until then
            auto mode = ensure_mode(wanted);
            if (!mode) {
                std::printf("%s\n", mode.message().c_str());
            } else {
                destroy_targets();
                mode_ = mode.value();
                if (Result<void> s = create_targets(); !s) return fail(s.message());
            }
        }
        wanted_mode_.reset();
        if (!swapchain_.handle) continue;  // closed while minimised

        const bool last = options_.frames > 0 && frame + 1 == options_.frames;
        const bool read_back = (last && !options_.screenshot.empty()) || want_screenshot_;
        std::vector<std::uint8_t> pixels;
#if VKADF_VIEWER_UI
        if (ui_) draw_ui();
        overlay_recorded_ = false;
#endif
        Result<void> drawn = draw_frame(read_back, &pixels);
#if VKADF_VIEWER_UI
        if (ui_ && !overlay_recorded_) ImGui::EndFrame();  // the frame was skipped: ImGui's ends unseen
#endif
        if (!drawn) return fail(drawn.message());
        if (last && read_back && pixels.empty()) {
            --frame;  // the swapchain was out of date and the frame skipped: draw it again
            continue;
        }
        if (read_back && !pixels.empty()) {
            std::string path = options_.screenshot;
            if (want_screenshot_) path = "vkadf-screenshot-" + std::to_string(++screenshots_) + ".png";
            want_screenshot_ = false;
            const VkExtent2D e = swapchain_.extent;  // unchanged: a recreate happens after the copy
            if (Result<void> s = write_png(path, int(e.width), int(e.height), pixels); !s) return fail(s.message());
            std::printf("wrote %s (%ux%u)\n", path.c_str(), e.width, e.height);
            std::fflush(stdout);
        }
    }
    vkDeviceWaitIdle(context_->device());
    for (FrameSlot& slot : slots_) read_pick(slot);  // a click in the last frames
    const std::size_t messages = context_->validation_message_count();
    shutdown();
    if (messages > 0) return fail(std::to_string(messages) + " Vulkan validation messages (see above)");
    return 0;
}

void Viewer::shutdown() {
    if (context_) {
        vkDeviceWaitIdle(context_->device());
        if (tracer_) destroy_targets();
#if VKADF_VIEWER_UI
        destroy_overlay(*context_, overlay_);
#endif
        destroy_host_buffer(*context_, readback_);
        destroy_swapchain(*context_, swapchain_);
        VkDevice device = context_->device();
        for (FrameSlot& slot : slots_) {
            if (slot.acquired) vkDestroySemaphore(device, slot.acquired, context_->allocator());
            if (slot.done) vkDestroyFence(device, slot.done, context_->allocator());
            if (slot.queries) vkDestroyQueryPool(device, slot.queries, context_->allocator());
            slot = FrameSlot{};
        }
        if (pool_) vkDestroyCommandPool(device, pool_, context_->allocator());
        pool_ = VK_NULL_HANDLE;
        for (auto& [mode, adf] : adfs_) destroy_gpu_adf(*context_, adf);
        adfs_.clear();
        tracer_.reset();
        if (surface_) vkDestroySurfaceKHR(context_->instance(), surface_, nullptr);
        surface_ = VK_NULL_HANDLE;
        context_.reset();
    }
    if (window_) glfwDestroyWindow(window_);
    window_ = nullptr;
    if (glfw_ready_) glfwTerminate();
    glfw_ready_ = false;
}

}  // namespace
}  // namespace viewer

int main(int argc, char** argv) {
    viewer::Options options;
    if (std::optional<int> status = viewer::parse_options(argc, argv, options)) return *status;
    viewer::Viewer app;
    return app.run(options);
}
