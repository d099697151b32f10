// The viewer under Xvfb: what it presents must be what `vkadf render` writes for the same view
// (with --no-ui; with the Dear ImGui panel, everywhere outside the panel), and the validation
// layer (with synchronization validation) must stay silent.
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include <unistd.h>

#include <gtest/gtest.h>
#include <OpenImageIO/imageio.h>

#include "support.h"

namespace {

namespace fs = std::filesystem;

// The viewer sits next to the CLI in the build folder (samples/viewer/CMakeLists.txt).
std::string viewer_path() { return (fs::path(VKADF_CLI).parent_path() / "vkadf-viewer").string(); }

bool have_xvfb() { return std::system("command -v xvfb-run > /dev/null 2>&1") == 0; }

std::string read_all(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(in), {});
}

struct Rgba {
    int width = 0, height = 0;
    std::vector<unsigned char> pixels;
};

Rgba read_png(const std::string& path) {
    Rgba image;
    auto in = OIIO::ImageInput::open(path);
    if (!in) return image;
    const OIIO::ImageSpec& spec = in->spec();
    if (spec.nchannels != 4) return image;
    std::vector<unsigned char> pixels(std::size_t(spec.width) * spec.height * 4);
    if (!in->read_image(0, 0, 0, 4, OIIO::TypeDesc::UINT8, pixels.data())) return image;
    image.width = spec.width;
    image.height = spec.height;
    image.pixels = std::move(pixels);
    return image;
}

int run(const std::string& command) {
    const int status = std::system(command.c_str());
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

const char* kBuild = " --max-level 6 --max-error 1e-3";

// -a picks a free display, starting at -n: a start per process keeps parallel ctest runs
// from racing for the same display number.
std::string xvfb_run() { return "xvfb-run -a -n " + std::to_string(100 + getpid() % 800) + " "; }

// Runs the viewer under Xvfb on the sample mesh for `frames` frames with `extra` options and
// `vkadf render` with `render_options`, and compares the presented frame with the rendered one.
// `input`: the bundled mesh with kBuild's options when empty.
void expect_viewer_matches_render(const std::string& extra, const std::string& render_options, int width, int height,
                                  const std::string& input = "", double least_lit = 0.135) {
    const std::string dir = vkadf::test::temp_dir();
    const std::string mesh = input.empty() ? vkadf::test::sample_mesh() + kBuild : input;
    const std::string shot = dir + "/viewer.png", ref = dir + "/render.png";
    const std::string out = dir + "/viewer.out", err = dir + "/viewer.err";

    // The viewer keeps two frames in flight, each with its own binding (and so its own
    // placeholder images): the submit-time synchronization checks (tests/support.cpp) stay on.
    // --no-ui: the traced frame alone, as before the panel (the panel's own tests are below).
    const std::string viewer = xvfb_run() + viewer_path() + " " + mesh + " --camera orbit:30,20,1.6 --no-ui " + extra +
                               " --screenshot " + shot + " --validation > " + out + " 2> " + err;
    ASSERT_EQ(run(viewer), 0) << viewer << "\nstdout:\n" << read_all(out) << "\nstderr:\n" << read_all(err);
    const std::string errors = read_all(err);
    EXPECT_EQ(errors.find("validation"), std::string::npos) << errors;
    EXPECT_EQ(errors.find("VUID"), std::string::npos) << errors;

    const std::string render = std::string(VKADF_CLI) + " render " + mesh + " --camera orbit:30,20,1.6 " +
                               render_options + " --quiet -o " + ref + " > " + out + " 2>&1";
    ASSERT_EQ(run(render), 0) << render << "\n" << read_all(out);

    const Rgba a = read_png(shot), b = read_png(ref);
    ASSERT_EQ(a.width, width);
    ASSERT_EQ(a.height, height);
    ASSERT_EQ(b.width, width);
    ASSERT_EQ(b.height, height);
    double sum = 0.0;
    std::size_t close = 0, lit = 0;
    const std::size_t pixels = std::size_t(a.width) * a.height;
    for (std::size_t p = 0; p < pixels; ++p) {
        int worst = 0;
        for (int c = 0; c < 3; ++c) {  // colour only: the swapchain's alpha is not presented
            const int d = std::abs(int(a.pixels[4 * p + c]) - int(b.pixels[4 * p + c]));
            sum += d;
            worst = std::max(worst, d);
        }
        close += worst <= 2;
        lit += a.pixels[4 * p] != a.pixels[0] || a.pixels[4 * p + 1] != a.pixels[1];
    }
    std::printf("viewer vs render: mean |diff| %.4f/255, %.4f%% of pixels within 2/255, %.1f%% not background\n",
                sum / (3.0 * pixels), 100.0 * double(close) / pixels, 100.0 * double(lit) / pixels);
    // Same ADF, camera and tracer: the presented pixels are the offscreen ones, exactly (as
    // measured: the swapchain copy or same-size nearest blit changes no colour).
    EXPECT_EQ(sum, 0.0) << "mean absolute difference (of 255): " << sum / (3.0 * pixels);
    EXPECT_EQ(close, pixels) << "pixels within 2/255";
    // And the frame is not blank: the bunny covers a good part of it (measured 13.9%).
    EXPECT_GT(double(lit) / pixels, least_lit);
}

TEST(Viewer, PresentsWhatTheOffscreenRendererRenders) {
    if (!have_xvfb()) GTEST_SKIP() << "xvfb-run is not installed (apt-get install xvfb)";
    if (!fs::exists(viewer_path())) GTEST_SKIP() << viewer_path() << " was not built (GLFW not found: libglfw3-dev)";
    expect_viewer_matches_render("--frames 3 --size 160x120", "--size 160x120", 160, 120);
}

// Scripted keys and a resize: 1 (build trilinear), resize (swapchain and targets re-created),
// 3 (build tricubic), L (level heat map). The last frame is the tricubic level heat map.
TEST(Viewer, KeysAndResizeStillPresentTheRightImage) {
    if (!have_xvfb()) GTEST_SKIP() << "xvfb-run is not installed (apt-get install xvfb)";
    if (!fs::exists(viewer_path())) GTEST_SKIP() << viewer_path() << " was not built (GLFW not found: libglfw3-dev)";
    expect_viewer_matches_render("--frames 10 --size 160x120 --events 2:1,4:240x180,6:3,8:L",
                                 "--size 240x180 --mode tricubic --view level", 240, 180);
}

// A scene file (vkadf build --scene): all its instances in the one trace, as `vkadf render` shows it.
TEST(Viewer, ShowsASceneFileAsRenderDoes) {
    if (!have_xvfb()) GTEST_SKIP() << "xvfb-run is not installed (apt-get install xvfb)";
    if (!fs::exists(viewer_path())) GTEST_SKIP() << viewer_path() << " was not built (GLFW not found: libglfw3-dev)";
    // Beside the test's folder, which expect_viewer_matches_render() makes afresh.
    const std::string scene =
        (fs::temp_directory_path() / ("vkadf-viewer-scene-" + std::to_string(getpid()) + ".adf")).string();
    const std::string build = std::string(VKADF_CLI) + " build " + VKADF_SOURCE_DIR +
                              "/tests/data/gltf/cubes6.glb --scene --max-level 5 --quiet -o " + scene +
                              " > /dev/null 2>&1";
    ASSERT_EQ(run(build), 0) << build;
    expect_viewer_matches_render("--frames 3 --size 160x120", "--size 160x120", 160, 120, scene,
                                 0.02);  // measured 2.3%
    fs::remove(scene);
}

// The panel's tests need a viewer built with Dear ImGui (libimgui-dev): its --help says so.
bool viewer_has_panel() {
    const std::string out = vkadf::test::temp_dir() + "/help.txt";
    return run(viewer_path() + " --help > " + out + " 2>&1") == 0 &&
           read_all(out).find("this build has no panel") == std::string::npos;
}

#define VKADF_REQUIRE_PANEL()                                                                                   \
    do {                                                                                                        \
        if (!have_xvfb()) GTEST_SKIP() << "xvfb-run is not installed (apt-get install xvfb)";                   \
        if (!fs::exists(viewer_path())) GTEST_SKIP() << viewer_path() << " was not built (GLFW not found)";     \
        if (!viewer_has_panel()) {                                                                              \
            if (vkadf::test::in_ci()) FAIL() << "CI: vkadf-viewer was built without Dear ImGui (libimgui-dev)"; \
            GTEST_SKIP() << "vkadf-viewer was built without Dear ImGui (libimgui-dev): no panel";               \
        }                                                                                                       \
    } while (0)

// The panel's window: samples/viewer/panel.h (kPanelX, kPanelY, kPanelWidth, kPanelMaxHeight).
bool inside_panel(int x, int y, int window_height) {
    const double bottom = 8.0 + std::min(470.0, window_height - 16.0);
    return x <= 8 + 270 && y <= bottom;
}

struct PanelRun {
    Rgba shot, ref;
    std::string out;
};

// The viewer with its panel at 480x320 for `frames` frames with `events`, under validation, and
// `vkadf render` of the same view.
PanelRun run_with_panel(int frames, const std::string& events) {
    PanelRun r;
    const std::string dir = vkadf::test::temp_dir();
    const std::string mesh = vkadf::test::sample_mesh() + kBuild;
    const std::string shot = dir + "/panel.png", ref = dir + "/render.png";
    const std::string out = dir + "/viewer.out", err = dir + "/viewer.err";
    const std::string viewer = xvfb_run() + viewer_path() + " " + mesh + " --camera orbit:30,20,1.6 --size 480x320 " +
                               "--frames " + std::to_string(frames) + (events.empty() ? "" : " --events " + events) +
                               " --screenshot " + shot + " --validation > " + out + " 2> " + err;
    EXPECT_EQ(run(viewer), 0) << viewer << "\nstdout:\n" << read_all(out) << "\nstderr:\n" << read_all(err);
    const std::string errors = read_all(err);
    EXPECT_EQ(errors.find("validation"), std::string::npos) << errors;
    EXPECT_EQ(errors.find("VUID"), std::string::npos) << errors;
    r.out = read_all(out);
    const std::string render = std::string(VKADF_CLI) + " render " + mesh +
                               " --camera orbit:30,20,1.6 --size 480x320 --quiet -o " + ref + " > " + err + " 2>&1";
    EXPECT_EQ(run(render), 0) << render << "\n" << read_all(err);
    r.shot = read_png(shot);
    r.ref = read_png(ref);
    return r;
}

bool same_colour(const Rgba& a, const Rgba& b, std::size_t p) {
    for (int c = 0; c < 3; ++c)
        if (a.pixels[4 * p + c] != b.pixels[4 * p + c]) return false;
    return true;
}

// The panel (render pass after the copy, under synchronization validation) draws in its window
// and nowhere else: outside it, the presented frame is `vkadf render`'s, bit for bit. A resize
// and back on the way re-creates the swapchain and the panel's framebuffers.
TEST(Viewer, PanelDrawsOnlyInItsWindow) {
    VKADF_REQUIRE_PANEL();
    const PanelRun r = run_with_panel(6, "1:400x300,3:480x320");
    ASSERT_EQ(r.shot.width, 480);
    ASSERT_EQ(r.shot.height, 320);
    ASSERT_EQ(r.ref.width, 480);
    ASSERT_EQ(r.ref.height, 320);
    std::size_t outside = 0, outside_same = 0, inside = 0, inside_changed = 0, outside_lit = 0;
    for (int y = 0; y < 320; ++y)
        for (int x = 0; x < 480; ++x) {
            const std::size_t p = std::size_t(y) * 480 + x;
            const bool same = same_colour(r.shot, r.ref, p);
            if (inside_panel(x, y, 320)) {
                ++inside;
                inside_changed += !same;
            } else {
                ++outside;
                outside_same += same;
                outside_lit += r.ref.pixels[4 * p] != r.ref.pixels[0] || r.ref.pixels[4 * p + 1] != r.ref.pixels[1];
            }
        }
    std::printf("panel: %zu of %zu pixels inside it changed; %zu of %zu outside the same (%zu lit)\n", inside_changed,
                inside, outside_same, outside, outside_lit);
    EXPECT_EQ(outside_same, outside);
    EXPECT_GT(outside_lit, outside / 50);   // some of the bunny is outside the panel
    EXPECT_GT(inside_changed, inside / 2);  // the panel is drawn (measured: most of it)
}

// A click (scripted: --events F:pick@XxY) reads the instance target under it: the bunny's one
// instance (id 0) or nothing, and the picked instance is tinted from then on.
TEST(Viewer, PanelPicksTheInstanceUnderTheCursorAndTintsIt) {
    VKADF_REQUIRE_PANEL();
    // A pixel of the bunny outside the panel, from a first run's reference render.
    const PanelRun first = run_with_panel(2, "1:pick@475x315");
    ASSERT_EQ(first.ref.width, 480);
    EXPECT_NE(first.out.find("picked nothing at (475, 315)"), std::string::npos) << first.out;
    // Well inside the silhouette: every pixel of a 9x9 square around it is the bunny's.
    const auto lit_at = [&](int x, int y) {
        const std::size_t p = std::size_t(y) * 480 + x;
        return first.ref.pixels[4 * p] != first.ref.pixels[0] || first.ref.pixels[4 * p + 1] != first.ref.pixels[1];
    };
    int hit_x = -1, hit_y = -1;
    for (int y = 20; y < 300 && hit_x < 0; ++y)
        for (int x = 300; x < 470 && hit_x < 0; ++x) {
            bool all = true;
            for (int dy = -4; dy <= 4 && all; ++dy)
                for (int dx = -4; dx <= 4 && all; ++dx) all = lit_at(x + dx, y + dy);
            if (all) {
                hit_x = x;
                hit_y = y;
            }
        }
    ASSERT_GE(hit_x, 0) << "no bunny pixel outside the panel";
    const std::string at = std::to_string(hit_x) + "x" + std::to_string(hit_y);
    const PanelRun r = run_with_panel(6, "1:pick@" + at);
    ASSERT_EQ(r.shot.width, 480);
    EXPECT_NE(r.out.find("picked instance 0 at (" + std::to_string(hit_x) + ", " + std::to_string(hit_y) + ")"),
              std::string::npos)
        << r.out;
    // Tinted (kHighlight = (1, 0.45, 0.15)): the bunny's pixels outside the panel lose green and
    // blue; the background stays as it was.
    std::size_t lit = 0, tinted = 0, background = 0, background_same = 0;
    for (int y = 0; y < 320; ++y)
        for (int x = 0; x < 480; ++x) {
            if (inside_panel(x, y, 320)) continue;
            const std::size_t p = std::size_t(y) * 480 + x;
            if (r.ref.pixels[4 * p] == r.ref.pixels[0] && r.ref.pixels[4 * p + 1] == r.ref.pixels[1]) {
                ++background;
                background_same += same_colour(r.shot, r.ref, p);
                continue;
            }
            ++lit;
            tinted += r.shot.pixels[4 * p + 1] < r.ref.pixels[4 * p + 1] &&
                      r.shot.pixels[4 * p + 2] < r.ref.pixels[4 * p + 2];
        }
    std::printf("picking: %zu of %zu bunny pixels tinted, %zu of %zu background pixels the same\n", tinted, lit,
                background_same, background);
    EXPECT_GT(lit, 0u);
    EXPECT_GT(tinted, lit * 9 / 10);
    EXPECT_EQ(background_same, background);
}

TEST(Viewer, NoDisplayIsAClearError) {
    if (!fs::exists(viewer_path())) GTEST_SKIP() << viewer_path() << " was not built (GLFW not found: libglfw3-dev)";
    const std::string dir = vkadf::test::temp_dir();
    const std::string err = dir + "/err.txt";
    const std::string command = "env -u DISPLAY -u WAYLAND_DISPLAY " + viewer_path() + " " +
                                vkadf::test::sample_mesh() + " --frames 1 > /dev/null 2> " + err;
    EXPECT_EQ(run(command), 1);
    EXPECT_NE(read_all(err).find("no display: run under xvfb-run or set DISPLAY"), std::string::npos) << read_all(err);
}

TEST(Viewer, BadArgumentsAreClearErrors) {
    if (!fs::exists(viewer_path())) GTEST_SKIP() << viewer_path() << " was not built (GLFW not found: libglfw3-dev)";
    const std::string dir = vkadf::test::temp_dir();
    const std::string err = dir + "/err.txt";
    struct Case {
        std::string args, message;
    };
    for (const Case& c :
         {Case{"", "no input"}, Case{"x.glb --size 10", "--size '10' is not WxH"}, Case{"x.glb --mode cubic", "cubic"},
          Case{"x.glb --screenshot a.png", "needs --frames"}, Case{"x.glb --max-level 40", "--max-level"},
          Case{"x.glb --frobnicate 1", "unknown option"}}) {
        EXPECT_EQ(run(viewer_path() + " " + c.args + " > /dev/null 2> " + err), 1) << c.args;
        EXPECT_NE(read_all(err).find(c.message), std::string::npos) << c.args << ": " << read_all(err);
    }
    EXPECT_EQ(run(viewer_path() + " --help > /dev/null 2>&1"), 0);
}

}  // namespace
