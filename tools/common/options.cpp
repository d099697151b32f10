#include "options.h"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "vkadf/adf.h"

namespace vkadf::options {

namespace {

// "%g" of a value, for defaults in help texts.
std::string shown(double v) {
    char text[32];
    std::snprintf(text, sizeof text, "%g", v);
    return text;
}

}  // namespace

Result<int> parse_integer(const std::string& text, const std::string& name, int lo, int hi) {
    char* end = nullptr;
    errno = 0;
    const long v = std::strtol(text.c_str(), &end, 10);
    if (text.empty() || *end != '\0' || errno == ERANGE || v < lo || v > hi)
        return Error{name + " must be an integer in " + std::to_string(lo) + ".." + std::to_string(hi) + ", not '" +
                     text + "'"};
    return int(v);
}

Result<double> parse_number(const std::string& text, const std::string& name) {
    char* end = nullptr;
    const double v = std::strtod(text.c_str(), &end);
    if (text.empty() || *end != '\0' || !std::isfinite(v))
        return Error{name + " must be a finite number, not '" + text + "'"};
    return v;
}

Result<double> parse_number(const std::string& text, const std::string& name, double lo, double hi) {
    auto v = parse_number(text, name);
    if (!v || v.value() < lo || v.value() > hi)
        return Error{name + " must be a number in " + shown(lo) + ".." + shown(hi) + ", not '" + text + "'"};
    return v;
}

Result<double> parse_positive(const std::string& text, const std::string& name) {
    auto v = parse_number(text, name);
    if (!v || !(v.value() > 0.0)) return Error{name + " must be a positive number, not '" + text + "'"};
    return v;
}

CLI::Option* add_integer(CLI::App& app, const std::string& name, int& value, int lo, int hi,
                         const std::string& description) {
    return add_parsed(
               app, name, value, [name, lo, hi](const std::string& t) { return parse_integer(t, name, lo, hi); },
               description)
        ->type_name("N");
}

CLI::Option* add_number(CLI::App& app, const std::string& name, double& value, const std::string& description) {
    return add_parsed(
               app, name, value, [name](const std::string& t) { return parse_number(t, name); }, description)
        ->type_name("X");
}

CLI::Option* add_size_option(CLI::App& app, glm::ivec2& size, int min_side) {
    const int max_side = int(kMaxImageSide);
    auto parse = [min_side, max_side](const std::string& text) -> Result<glm::ivec2> {
        const std::size_t x = text.find('x');
        const Error refused{"--size '" + text + "' is not WxH with width and height in " + std::to_string(min_side) +
                            ".." + std::to_string(max_side) + " (e.g. 512x512)"};
        if (x == std::string::npos) return refused;
        auto w = parse_integer(text.substr(0, x), "width", min_side, max_side);
        auto h = parse_integer(text.substr(x + 1), "height", min_side, max_side);
        if (!w || !h) return refused;
        return glm::ivec2(w.value(), h.value());
    };
    return add_parsed(app, "--size", size, parse,
                      "image size, sides " + std::to_string(min_side) + ".." + std::to_string(max_side) + " (default " +
                          std::to_string(size.x) + "x" + std::to_string(size.y) + ")")
        ->type_name("WxH");
}

void add_camera_options(CLI::App& app, CameraOptions& camera) {
    const Orbit& o = camera.orbit;
    add_parsed(app, "--camera", camera.orbit, parse_orbit,
               "degrees, degrees, multiples of the bbox diagonal\n(default orbit:" + shown(o.azimuth_degrees) + "," +
                   shown(o.elevation_degrees) + "," + shown(o.distance) + ")")
        ->type_name("orbit:AZ,EL,DIST");
    auto fov = [](const std::string& text) -> Result<double> {
        auto v = parse_number(text, "--fov");
        if (!v || !(v.value() > 0.0 && v.value() < 180.0))
            return Error{"--fov must be between 0 and 180 degrees (exclusive), not '" + text + "'"};
        return v;
    };
    add_parsed(app, "--fov", camera.fov, fov, "vertical field of view (default " + shown(camera.fov) + ")")
        ->type_name("DEG");
}

void add_depth_normal_outputs(CLI::App& app, std::string& depth, std::string& normal) {
    app.add_option("--depth", depth, "depth: t along the unit ray, +inf on a miss (channel Z)")->type_name("D.exr");
    app.add_option("--normal", normal, "unit world normal, (0,0,0) on a miss (channels R,G,B)")->type_name("N.exr");
}

std::vector<CLI::Option*> add_trace_options(CLI::App& app, TraceOptions& options) {
    auto steps = [](const std::string& text) -> Result<std::uint32_t> {
        auto n = parse_integer(text, "--max-steps", 1, int(kMaxTraceSteps));
        if (!n) return n.error();
        return std::uint32_t(n.value());
    };
    std::vector<CLI::Option*> added;
    added.push_back(add_parsed(app, "--max-steps", options.max_steps, steps,
                               "sphere-tracing steps per ray, 1.." + std::to_string(kMaxTraceSteps) + " (default " +
                                   std::to_string(options.max_steps) + ")")
                        ->type_name("N"));
    auto epsilon = [](const std::string& text) -> Result<float> {
        auto e = parse_number(text, "--hit-epsilon");
        if (!e) return e.error();
        return float(e.value());
    };
    added.push_back(
        add_parsed(app, "--hit-epsilon", options.hit_epsilon, epsilon,
                   "surface threshold, relative to the root side (default " + shown(options.hit_epsilon) + ")")
            ->type_name("E"));
    return added;
}

std::vector<CLI::Option*> add_build_options(CLI::App& app, MeshBuild& build, const std::string& group, bool with_mode) {
    BuildParams& params = build.params;
    std::vector<CLI::Option*> added;
    if (with_mode)
        added.push_back(
            add_parsed(app, "--mode", params.mode, parse_mode,
                       std::string("reconstruction: pseudo-tricubic, trilinear, tricubic or\n"
                                   "trilinear-normals (trilinear, normals from stored gradients);\ndefault ") +
                           to_string(params.mode))
                ->type_name("M"));
    added.push_back(add_integer(app, "--max-level", params.max_level, kMinLevel, kMaxLevel,
                                "deepest octree level, " + std::to_string(kMinLevel) + ".." +
                                    std::to_string(kMaxLevel) + " (default " + std::to_string(params.max_level) + ")"));
    added.push_back(
        add_number(app, "--max-error", params.max_error,
                   "max reconstruction error at the test points, relative to the\nroot cube's side (default " +
                       shown(params.max_error) + ")")
            ->type_name("E"));
    added.push_back(
        add_parsed(app, "--gradients", params.gradients, parse_gradients,
                   std::string("corner gradients on the GPU: oct16 (a unit vector in 16 bits, mean\n"
                               "error 0.32 deg) or fp16 (twice the bytes, the chapter's precision);\ndefault ") +
                       to_string(params.gradients))
            ->type_name("G"));
    const bool surface = params.surface;
    CLI::Option* refine_surface = app.add_flag_function(
        "--surface", [&params](std::int64_t) { params.surface = true; },
        std::string("refine only cells that can hold the surface") + (surface ? " (default)" : ""));
    added.push_back(refine_surface);
    added.push_back(
        app.add_flag_function(
               "--full", [&params](std::int64_t) { params.surface = false; },
               std::string("refine every cell until it meets the error bound") + (surface ? "" : " (default)"))
            ->excludes(refine_surface));
    added.push_back(app.add_flag("--strict", params.strict,
                                 "keep the error bound between test points too (117 test points per\n"
                                 "cell against 0.75 x max error; the default is the chapter's 27 points)"));
    auto mib = [](const std::string& text) -> Result<std::size_t> {
        auto n = parse_integer(text, "--max-memory", 1, 1 << 30);
        if (!n) return n.error();
        return std::size_t(n.value()) << 20;
    };
    added.push_back(add_parsed(app, "--max-memory", params.max_memory_bytes, mib,
                               "stop with an error if the build would need more (default: half of RAM)")
                        ->type_name("MIB"));
    added.push_back(add_parsed(app, "--sign", build.sign, parse_sign_method,
                               "inside/outside: auto (default: right on any mesh; pseudonormals where\n"
                               "proven exact, else the winding number), winding, or pseudonormal\n"
                               "(closed meshes known to be free of self-intersections)")
                        ->type_name("S"));
    for (CLI::Option* option : added) option->group(group);
    return added;
}

CLI::Option* add_validation_flag(CLI::App& app, bool& on, bool from_environment) {
    if (from_environment) {
        const char* env = std::getenv("VKADF_VALIDATION");
        on = on || (env && std::string(env) == "1");
    }
    return app.add_flag("--validation", on,
                        std::string("run under the Vulkan validation layer") +
                            (from_environment ? " (or VKADF_VALIDATION=1)" : "") +
                            ";\nany message it reports makes the exit status 1");
}

CLI::Option* add_corners_option(CLI::App& app, std::optional<CornerPath>& corners) {
    return add_parsed(app, "--corners", corners, parse_corner_path,
                      "corner samples in a perfect hash (hash) or in bricks of a 3D image (image);\n"
                      "default: image on discrete and integrated GPUs, hash on CPU devices")
        ->type_name("hash|image");
}

namespace {

// CLI11's help with the usage line and the description first, as vkadf's tools have always
// printed them. Exclusions are said in the options' descriptions where they matter: CLI11's
// "Excludes:" lists would repeat them on every line of the options concerned.
class Help : public CLI::Formatter {
public:
    Help(std::string usage, std::string description) : usage_(std::move(usage)), description_(std::move(description)) {
        label("Positionals", "Arguments");
    }
    std::string make_usage(const CLI::App*, std::string) const override { return "usage: " + usage_ + "\n"; }
    std::string make_help(const CLI::App* app, std::string name, CLI::AppFormatMode mode) const override {
        if (mode == CLI::AppFormatMode::Sub) return make_expanded(app);
        return make_usage(app, name) + (description_.empty() ? "" : "\n" + description_ + "\n") +
               make_positionals(app) + make_groups(app, mode) + make_subcommands(app, mode) + "\n" + make_footer(app);
    }
    // An option group (compare's --diag or --diag-of) is listed like any group of options.
    std::string make_expanded(const CLI::App* sub) const override {
        if (!sub->get_name().empty()) return CLI::Formatter::make_expanded(sub);
        return make_group(sub->get_group(), false, sub->get_options([sub](const CLI::Option* o) {
            return o->nonpositional() && o != sub->get_help_ptr();
        }));
    }
    std::string make_option_opts(const CLI::Option* option) const override {
        std::string opts;
        if (option->nonpositional() && option->get_type_size() != 0 && !option->get_type_name().empty())
            opts += " " + get_label(option->get_type_name());
        if (option->get_expected_max() == CLI::detail::expected_max_vector_size) opts += " ...";
        if (option->get_required()) opts += " " + get_label("REQUIRED");
        return opts;
    }

private:
    std::string usage_, description_;
};

// CLI11 reports a refused value as "NAME: MESSAGE"; vkadf's messages name the option
// themselves, so the prefix goes where it would be said twice.
std::string without_repeated_name(const std::string& message) {
    const std::size_t colon = message.find(": ");
    if (colon == std::string::npos) return message;
    const std::string name = message.substr(0, colon);
    const std::string rest = message.substr(colon + 2);
    return rest.rfind(name, 0) == 0 ? rest : message;
}

}  // namespace

void describe(CLI::App& app, const std::string& usage, const std::string& description) {
    app.formatter(std::make_shared<Help>(usage, description));
    app.set_help_flag("-h,--help", "print this help");
}

Refusal refusal(const CLI::App& tool, const CLI::ParseError& error) {
    const CLI::App* command = &tool;
    for (bool deeper = true; deeper;) {
        deeper = false;
        for (const CLI::App* sub : command->get_subcommands())
            if (!sub->get_name().empty()) {
                command = sub;
                deeper = true;
                break;
            }
    }
    // CLI11 checks values before it answers --help; the help was asked for all the same.
    const bool asked = [&] {
        for (const CLI::App* app = command; app; app = app->get_parent())
            if (app->get_help_ptr() && app->get_help_ptr()->count() > 0) return true;
        return false;
    }();
    if (asked || dynamic_cast<const CLI::CallForHelp*>(&error) || dynamic_cast<const CLI::CallForAllHelp*>(&error))
        return {Refusal::Kind::help, command, ""};
    if (dynamic_cast<const CLI::CallForVersion*>(&error)) return {Refusal::Kind::version, command, error.what()};

    const std::vector<std::string> left = tool.remaining(true);  // what no option or argument took
    for (const std::string& arg : left)
        if (arg.size() > 1 && arg[0] == '-') return {Refusal::Kind::unknown_option, command, arg};
    if (dynamic_cast<const CLI::ArgumentMismatch*>(&error)) {  // "-o: 1 required OUT.adf missing"
        const std::string message = error.what();
        return {Refusal::Kind::missing_value, command, message.substr(0, message.find(": "))};
    }
    for (const CLI::Option* option : command->get_options())
        if (option->get_positional() && option->get_required() && option->count() == 0)
            return {Refusal::Kind::missing_argument, command, option->get_name()};
    if (!left.empty()) return {Refusal::Kind::extra_argument, command, left.front()};
    for (const CLI::Option* option : command->get_options())
        if (option->nonpositional() && option->get_required() && option->count() == 0)
            return {Refusal::Kind::missing_option, command, option->get_name() + " " + option->get_type_name()};
    // Option groups that need one of their options ("--diag D or --diag-of FILE").
    for (const CLI::App* group : command->get_subcommands({})) {
        if (!group->get_name().empty() || group->get_require_option_min() == 0) continue;
        std::size_t given = 0;
        std::string names;
        for (const CLI::Option* option : group->get_options()) {
            if (option == group->get_help_ptr()) continue;  // CLI11 gives groups their parent's
            given += option->count() > 0;
            names += (names.empty() ? "" : " or ") + option->get_name() + " " + option->get_type_name();
        }
        if (given < group->get_require_option_min()) return {Refusal::Kind::missing_option, command, names};
    }
    return {Refusal::Kind::bad_value, command, without_repeated_name(error.what())};
}

std::optional<int> parse(CLI::App& app, int argc, char** argv, const std::string& program, int usage_status) {
    try {
        app.parse(argc, argv);
        return std::nullopt;
    } catch (const CLI::ParseError& error) {
        const Refusal r = refusal(app, error);
        std::string message;
        switch (r.kind) {
            case Refusal::Kind::help: std::fputs(app.help().c_str(), stdout); return 0;
            case Refusal::Kind::version: std::printf("%s\n", r.what.c_str()); return 0;
            case Refusal::Kind::unknown_option: message = "unknown option '" + r.what + "' (see --help)"; break;
            case Refusal::Kind::missing_value: message = r.what + " needs a value (see --help)"; break;
            case Refusal::Kind::missing_argument: message = "no " + r.what + " given (see --help)"; break;
            case Refusal::Kind::extra_argument: message = "unexpected argument '" + r.what + "' (see --help)"; break;
            case Refusal::Kind::missing_option: message = "missing " + r.what + " (see --help)"; break;
            case Refusal::Kind::bad_value: message = r.what; break;
        }
        std::fprintf(stderr, "%s: %s\n", program.c_str(), message.c_str());
        return usage_status;
    }
}

}  // namespace vkadf::options
