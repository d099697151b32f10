// The command-line options several vkadf tools take, each defined once on CLI11, the checks
// behind them, and how a command line CLI11 refuses is reported. The vkadf CLI, vkadf-reproduce,
// vkadf-openvdb-peer and the viewer and embedding samples build their command lines from these.
#pragma once

#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <CLI/CLI.hpp>
#include <glm/glm.hpp>

#include "vkadf/build.h"
#include "vkadf/camera.h"
#include "vkadf/distance.h"
#include "vkadf/result.h"
#include "vkadf/tracer.h"

namespace vkadf::options {

// ---- Values ------------------------------------------------------------------------------
// Checks carry no description of their own: the option's type name and help text say what it
// takes, and a required option's type name is what "missing -o OUT.png" names.
// Whole-string parses in base 10 (CLI11's own conversion reads "010" as octal). Their messages
// name the option, as every message of vkadf's tools always has.
Result<int> parse_integer(const std::string& text, const std::string& name, int lo, int hi);
Result<double> parse_number(const std::string& text, const std::string& name);  // finite
Result<double> parse_number(const std::string& text, const std::string& name, double lo, double hi);
Result<double> parse_positive(const std::string& text, const std::string& name);  // finite, > 0

// An option whose text `parse` (text -> Result<T>) reads into `value`: CLI11 checks the text
// with it, so a refusal says what the parser says ("unknown reconstruction 'cubic': ...").
template <class T, class Parse>
CLI::Option* add_parsed(CLI::App& app, const std::string& name, T& value, Parse parse, const std::string& description) {
    CLI::Option* option = app.add_option_function<std::string>(
        name, [&value, parse](const std::string& text) { value = parse(text).value(); }, description);
    option->check(CLI::Validator(
        [parse](std::string& text) {
            auto parsed = parse(text);
            return parsed ? std::string() : parsed.message();
        },
        ""));
    return option;
}

// --NAME N, an integer in lo..hi.
CLI::Option* add_integer(CLI::App& app, const std::string& name, int& value, int lo, int hi,
                         const std::string& description);
// --NAME X, a finite number.
CLI::Option* add_number(CLI::App& app, const std::string& name, double& value, const std::string& description);

// ---- Options shared by several tools -----------------------------------------------------
// --size WxH, each side min_side..kMaxImageSide; `size` holds the default.
CLI::Option* add_size_option(CLI::App& app, glm::ivec2& size, int min_side = 1);

struct CameraOptions {
    Orbit orbit;        // --camera orbit:AZ,EL,DIST
    double fov = 40.0;  // --fov DEG: vertical, in (0, 180)
};
void add_camera_options(CLI::App& app, CameraOptions& camera);

// --depth D.exr and --normal N.exr: the outputs every picture is compared by (docs/conventions.md).
void add_depth_normal_outputs(CLI::App& app, std::string& depth, std::string& normal);

// --max-steps N (1..kMaxTraceSteps) and --hit-epsilon E, into `options` (whose values are the
// defaults); validate(TraceOptions) checks the epsilon's range. Returns the options it added.
std::vector<CLI::Option*> add_trace_options(CLI::App& app, TraceOptions& options);

// A build from a mesh: how the distance oracle signs distances, and the builder's parameters.
struct MeshBuild {
    SignMethod sign = SignMethod::automatic;
    BuildParams params;
};
// --mode (unless with_mode is false: vkadf bench takes a list instead), --max-level,
// --max-error, --gradients, --surface/--full, --strict, --max-memory, --sign, into `build`
// (whose values are the defaults), listed under `group` in the help. validate(BuildParams)
// checks what depends on more than one value (and max error > 0) when a build starts. Returns
// the options it added.
std::vector<CLI::Option*> add_build_options(CLI::App& app, MeshBuild& build, const std::string& group,
                                            bool with_mode = true);

// --validation: the Vulkan validation layer. With from_environment, VKADF_VALIDATION=1 turns it
// on too (the vkadf CLI and the reproduction).
CLI::Option* add_validation_flag(CLI::App& app, bool& on, bool from_environment);

// --corners hash|image: where the GpuAdf keeps its corner samples (vkadf/gpu.h, CornerPath);
// unset, the device's own choice (preferred_corner_path).
CLI::Option* add_corners_option(CLI::App& app, std::optional<CornerPath>& corners);

// ---- Help --------------------------------------------------------------------------------
// CLI11's generated help, after vkadf's usage line ("usage: vkadf build MESH.glb -o OUT.adf
// [options]") and the description.
void describe(CLI::App& app, const std::string& usage, const std::string& description);

// ---- Refused command lines ---------------------------------------------------------------
// What is wrong with a command line CLI11 refused, worked out from what it parsed, in the order
// vkadf's tools have always reported it: a request for help or the version; an unknown option
// or one that lacks its value; a missing or an extra argument; a missing required option; and
// only then a value that its check refused (or CLI11's own message, e.g. for an exclusion).
struct Refusal {
    enum class Kind {
        help,              // `command`'s help was asked for
        version,           // `what` is the version text
        unknown_option,    // `what`: the option as given
        missing_value,     // `what`: the option's name
        missing_argument,  // `what`: the positional argument's name
        extra_argument,    // `what`: the argument
        missing_option,    // `what`: "-o OUT.png", or "--diag D or --diag-of FILE"
        bad_value,         // `what`: the message
    };
    Kind kind = Kind::bad_value;
    const CLI::App* command = nullptr;  // the (sub)command concerned; its help() is the usage
    std::string what;
};
Refusal refusal(const CLI::App& tool, const CLI::ParseError& error);

// Parses the command line of a tool without subcommands. A refused one is reported as
// "PROGRAM: ..." on stderr (help on stdout), and the exit status to return comes back: 0 for
// help, else usage_status.
std::optional<int> parse(CLI::App& app, int argc, char** argv, const std::string& program, int usage_status);

}  // namespace vkadf::options
