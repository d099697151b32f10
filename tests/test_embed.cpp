// The embedding sample (samples/embed): a host with its own raw-Vulkan device and raster
// pipeline borrows it to vkadf, traces two bunny instances into its own images in the same
// command buffer and depth-composites them with a plane and an orange box that pierces one
// of them. It must get occlusion right both ways, under the validation layer with
// synchronization validation, with not one message.
//
// --probe makes the sample work out per pixel, on the CPU, which layer must win (from the
// traced hw_depth it read back before compositing and an exact ray cast of the box and
// plane, leaving out pixels next to a silhouette) and count the pixels of each kind and the
// composite pixels of the wrong colour; it also names a typical pixel of each kind and its
// colour in the composite.
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "support.h"

namespace fs = std::filesystem;

namespace {

std::string embed_path() { return (fs::path(VKADF_CLI).parent_path() / "vkadf-embed").string(); }

struct EmbedRun {
    int status;
    std::string out;  // stdout
    std::string err;  // stderr
};

std::string read_file(const std::string& path) {
    std::ifstream f(path, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
}

EmbedRun run_embed(const std::string& arguments, const std::string& dir) {
    const std::string err_path = dir + "/stderr.txt";
    const std::string command = embed_path() + " " + arguments + " 2>" + err_path;
    FILE* pipe = popen(command.c_str(), "r");
    std::string out;
    char buffer[4096];
    while (pipe && fgets(buffer, sizeof buffer, pipe)) out += buffer;
    const int status = pipe ? pclose(pipe) : -1;
    return {WIFEXITED(status) ? WEXITSTATUS(status) : 128, out, read_file(err_path)};
}

struct Rgb {
    int r, g, b;
};
Rgb colour_of(const nlohmann::json& kind) {
    return {kind["colour"][0].get<int>(), kind["colour"][1].get<int>(), kind["colour"][2].get<int>()};
}

}  // namespace

TEST(Embed, DepthCompositeOccludesBothWaysWithCleanValidation) {
    if (!fs::exists(embed_path())) GTEST_SKIP() << embed_path() << " is not built";
    const std::string dir = vkadf::test::temp_dir();
    const std::string png = dir + "/embed.png";
    const EmbedRun r = run_embed("--validation --size 160x120 --probe -o " + png, dir);
    ASSERT_EQ(r.status, 0) << r.out << r.err;
    EXPECT_EQ(r.err.find("validation"), std::string::npos) << r.err;
    const auto report = nlohmann::json::parse(r.out, nullptr, false);
    ASSERT_FALSE(report.is_discarded()) << "not JSON: " << r.out;
    EXPECT_EQ(report["validation_messages"].get<int>(), 0);
    EXPECT_EQ(report["width"].get<int>(), 160);
    EXPECT_EQ(report["height"].get<int>(), 120);

    // Both kinds of occlusion happen, and the composite shows the right layer at every such
    // pixel: measured 467 ADF-in-front, 86 box-in-front and 9,354 plane pixels, none wrong.
    const auto& adf_front = report["adf_over_box"];
    const auto& box_front = report["box_over_adf"];
    const auto& plane = report["plane"];
    EXPECT_GE(adf_front["pixels"].get<int>(), 453);
    EXPECT_GE(box_front["pixels"].get<int>(), 83);
    EXPECT_GE(plane["pixels"].get<int>(), 9073);
    for (const auto* kind : {&adf_front, &box_front, &plane}) EXPECT_EQ((*kind)["wrong"].get<int>(), 0) << kind->dump();

    // A pixel where the ADF is in front of the box shows the tracer's grey shading...
    ASSERT_TRUE(adf_front.contains("colour"));
    const Rgb a = colour_of(adf_front);
    EXPECT_LE(std::max({a.r, a.g, a.b}) - std::min({a.r, a.g, a.b}), 12) << adf_front.dump();
    EXPECT_GT(a.r, 80) << "lit grey, not the dark background: " << adf_front.dump();
    // ...one where the box is in front of the ADF the box's orange...
    ASSERT_TRUE(box_front.contains("colour"));
    const Rgb b = colour_of(box_front);
    EXPECT_GT(b.r, b.g + 30) << box_front.dump();
    EXPECT_GT(b.g, b.b + 30) << box_front.dump();
    // ...and one of the plane its blue-grey.
    ASSERT_TRUE(plane.contains("colour"));
    const Rgb p = colour_of(plane);
    EXPECT_GT(p.b, p.r + 30) << plane.dump();

    // The host lighting pass put the instances' shadows and contact occlusion on the plane and
    // the box (measured: 1,787 shadowed and 1,046 occluded pixels of 19,200).
    const auto& light = report["host_lighting"];
    EXPECT_TRUE(light["on"].get<bool>());
    EXPECT_GE(light["shadowed_pixels"].get<int>(), 1500) << light.dump();
    EXPECT_GE(light["occluded_pixels"].get<int>(), 900) << light.dump();

    // The picture was written: a PNG file.
    const std::string bytes = read_file(png);
    ASSERT_GT(bytes.size(), 8u);
    EXPECT_EQ(bytes.substr(1, 3), "PNG");
}

TEST(Embed, BadArgumentsFailClearlyAndWriteNothing) {
    if (!fs::exists(embed_path())) GTEST_SKIP() << embed_path() << " is not built";
    const std::string dir = vkadf::test::temp_dir();
    const std::string png = dir + "/never.png";
    EmbedRun r = run_embed("--size 160x120", dir);  // no -o
    EXPECT_NE(r.status, 0);
    EXPECT_NE(r.err.find("-o OUT.png"), std::string::npos) << r.err;
    r = run_embed("--size 3x2 -o " + png, dir);
    EXPECT_NE(r.status, 0);
    EXPECT_NE(r.err.find("--size"), std::string::npos) << r.err;
    r = run_embed("--size 160x120 -o " + png + " " + dir + "/missing.adf", dir);
    EXPECT_NE(r.status, 0);
    EXPECT_NE(r.err.find("missing.adf"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("does not exist"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(png));
}
