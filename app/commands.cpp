#include "app/commands.hpp"

#include <fmt/format.h>

#include <cstdio>
#include <filesystem>

#include "uq/field_export.hpp"
#include "uq/results_store.hpp"
#include "uq/runner.hpp"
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
    const uq::Study study = uq::load_study(opt.study_path);
    uq::Console console(opt.level);
    uq::RunOptions run;
    run.threads = opt.threads;
    if (!opt.output.empty()) run.output = opt.output;
    run.version = opt.version;
    run.console = &console;
    run.transport = opt.transport;
    const uq::StudyOutcome outcome = uq::run_study(study, run);
    if (opt.transport && opt.transport->rank() != 0) return 0;
    // The summary is the result: printed even with --quiet.
    std::fputs("\n", stdout);
    std::fputs(uq::summary_table(outcome.summaries).c_str(), stdout);
    std::fputs("\n", stdout);
    std::fputs(uq::error_table(outcome.summaries).c_str(), stdout);
    std::fprintf(stdout, "\n%d realization(s) run, %d resumed, %.1f s; results in %s\n",
                 outcome.realizations_run, outcome.realizations_resumed, outcome.wall_seconds,
                 outcome.results_path.string().c_str());
    return 0;
}

int calibrate_command(const Options& opt) {
    uq::load_study(opt.study_path);
    return not_available("calibrate", "the calibration work");
}

int field_command(const Options& opt) {
    const uq::Study study = uq::load_study(opt.study_path);
    uq::Console console(opt.level);
    uq::FieldRunOptions fo;
    fo.draws = opt.draws;
    if (!opt.output.empty()) fo.output = opt.output;
    fo.vtk = !opt.no_vtk;
    fo.console = &console;
    const auto rows = uq::run_field_study(study, fo);
    std::fputs("\n", stdout);
    std::fputs(uq::field_table(rows).c_str(), stdout);
    return 0;
}

int report_command(const Options& opt) {
    std::error_code ec;
    if (!std::filesystem::exists(opt.study_path, ec))
        throw UsageError(fmt::format("{}: results file not found", opt.study_path));
    uq::ResultsFile file;
    try {
        file = uq::ResultsStore::read(opt.study_path);
    } catch (const std::runtime_error& e) {
        throw UsageError(e.what());
    }
    uq::Study study;
    try {
        study = uq::parse_study(file.study_text, opt.study_path);
    } catch (const uq::StudyError& e) {
        throw UsageError(fmt::format("{}: the stored study text does not parse with this rftdem ({}): {}",
                                     opt.study_path, file.rftdem_version, e.what()));
    }
    const auto summaries = file.summaries.empty() ? uq::summarize(study, file.records) : file.summaries;
    std::fprintf(stdout, "%s: study '%s', %zu realization(s), written by %s\n\n", opt.study_path.c_str(),
                 study.study.name.c_str(), file.records.size(), file.rftdem_version.c_str());
    std::fputs(uq::summary_table(summaries).c_str(), stdout);
    std::fputs("\n", stdout);
    std::fputs(uq::error_table(summaries).c_str(), stdout);
    for (const auto& m : file.study_metrics) std::fprintf(stdout, "%s = %g\n", m.name.c_str(), m.value);
    return 0;
}

}  // namespace rftdem::app
