#include <cstdio>

#include "cli.h"

namespace vkadf::cli {

int cmd_info(int argc, char** argv) {
    OptionSpec spec;
    spec.flags = {"--json"};
    auto args = parse_args(argc, argv, 2, spec, "info");
    if (!args) return fail(args.message());
    const std::string problem = usage_problem(*args, 1, 1, "one .adf file");
    if (args->has("--help") || !problem.empty()) {
        std::FILE* out = usage_stream(*args, "info", problem);
        std::fprintf(out, "usage: vkadf info IN.adf [--json]\n\nPrints what an .adf file holds (validated on load).\n");
        return args->has("--help") ? 0 : 2;
    }
    auto adf = load_adf(args->positional[0]);
    if (!adf) return fail(adf.message());
    if (args->has("--json")) {
        std::printf("%s\n", adf_json(adf.value()).dump().c_str());
    } else {
        print_adf_summary(adf.value());
    }
    return 0;
}

}  // namespace vkadf::cli
