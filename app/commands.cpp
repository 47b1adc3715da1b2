#include "app/commands.hpp"

#include <fmt/format.h>

#include <cstdio>

#include "uq/study.hpp"

namespace rftdem::app {
namespace {

int not_available(const char* what, const char* issue) {
    std::fprintf(stderr,
                 "rftdem: '%s' is not available yet (it lands with %s); the study file was "
                 "validated and nothing was run.\n",
                 what, issue);
    return 1;
}

}  // namespace

int check_command(const Options& opt) {
    const uq::Study study = uq::load_study(opt.study_path);
    uq::Console console(opt.level);
    const auto points = uq::sweep_points(study);
    console.info(fmt::format("{}: valid study '{}': {} sweep point(s) x {} size(s) x {} realization(s)",
                             opt.study_path, study.study.name, points.size(),
                             study.specimen.diameters_mm.size(), study.monte_carlo.realizations));
    std::fputs(uq::to_toml(study).c_str(), stdout);
    return 0;
}

int run_command(const Options& opt) {
    uq::load_study(opt.study_path);
    return not_available("run", "issue 5 (UQ studies)");
}

int calibrate_command(const Options& opt) {
    uq::load_study(opt.study_path);
    return not_available("calibrate", "the calibration work");
}

int field_command(const Options& opt) {
    uq::load_study(opt.study_path);
    return not_available("field", "issue 4 (random fields)");
}

int report_command(const Options&) { return not_available("report", "issue 5 (UQ studies)"); }

}  // namespace rftdem::app
