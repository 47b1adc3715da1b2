#include "app/commands.hpp"

#include <fmt/format.h>

#include <cstdio>
#include <filesystem>

#include "calibration/calibrate.hpp"
#include "calibration/monte_carlo.hpp"
#include "uq/field_export.hpp"
#include "uq/results_store.hpp"
#include "uq/runner.hpp"
#include "uq/study.hpp"

namespace rftdem::app {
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
    const uq::Study study = uq::load_study(opt.study_path);
    calibration::validate_calibration_study(study);
    uq::Console console(opt.level);
    const bool root = !opt.transport || opt.transport->rank() == 0;
    const std::filesystem::path source = opt.study_path;
    const std::filesystem::path stem = source.parent_path() / source.stem();
    const std::filesystem::path out_path = opt.output.empty() ? stem.string() + "-calibrated.toml" : opt.output;
    const std::filesystem::path work = stem.string() + "-calibration";

    uq::RunOptions run;
    run.threads = opt.threads;
    run.version = opt.version;
    run.transport = opt.transport;
    uq::Console inner(uq::Console::Level::quiet);
    run.console = opt.level == uq::Console::Level::verbose ? &console : &inner;
    console.info(fmt::format("calibrating {} parameter(s) of '{}' to sigma_c = {} MPa, m = {} ({} realizations per "
                             "evaluation, at most {} evaluations; runs kept in {})",
                             study.calibration.parameters.size(), study.study.name,
                             study.calibration.target_strength_mpa, study.calibration.target_weibull_modulus,
                             study.monte_carlo.realizations, study.calibration.max_evaluations, work.string()));
    const auto outcome = calibration::calibrate(study, calibration::monte_carlo_simulator(run, work), &console);

    // Validation on fresh seeds (MODEL.md 7.1): a different study seed, more realizations.
    uq::Study validation = outcome.calibrated;
    validation.study.seed = study.study.seed + 1000003;
    validation.monte_carlo.realizations = study.calibration.validation_realizations;
    run.output = work / "validation.h5";
    const auto checked = uq::run_study(validation, run);
    if (!root) return 0;

    uq::Study calibrated = outcome.calibrated;
    calibrated.study.name = study.study.name + "-calibrated";
    calibrated.study.output = out_path.stem().string() + ".h5";
    const std::string text = "# written by rftdem calibrate from " + opt.study_path + "\n" + uq::to_toml(calibrated);
    {
        const auto tmp = out_path.string() + ".tmp";
        std::FILE* f = std::fopen(tmp.c_str(), "w");
        if (!f) throw std::runtime_error(fmt::format("{}: cannot be written", tmp));
        std::fputs(text.c_str(), f);
        std::fclose(f);
        std::filesystem::rename(tmp, out_path);
    }
    std::fputs("\n", stdout);
    std::fprintf(stdout, "%-4s  %-60s  %10s  %8s  %10s\n", "eval", "parameters", "sigma_c", "m", "objective");
    for (std::size_t k = 0; k < outcome.history.size(); ++k) {
        const auto& e = outcome.history[k];
        std::string p;
        for (std::size_t i = 0; i < e.parameters.size(); ++i)
            p += fmt::format("{}{}={:.4g}", i ? " " : "", study.calibration.parameters[i], e.parameters[i]);
        std::fprintf(stdout, "%-4zu  %-60s  %10.3f  %8.3f  %10.3e\n", k, p.c_str(),
                     e.statistics.characteristic_strength_mpa, e.statistics.weibull_modulus, e.objective);
    }
    std::fprintf(stdout, "\nstopped: %s; %s\n", outcome.stop_reason.c_str(),
                 outcome.converged ? "both targets met within calibration.tolerance"
                                   : "targets NOT met within calibration.tolerance");
    if (!checked.summaries.empty()) {
        const auto& v = checked.summaries.front();
        std::fprintf(stdout,
                     "validation on fresh seeds (%d realizations): sigma_c = %.2f MPa [%.2f, %.2f] (target %.2f), "
                     "m = %.2f [%.2f, %.2f] (target %.2f)\n",
                     v.realizations, v.lsq.characteristic_strength, v.intervals.lsq_characteristic_strength.lower,
                     v.intervals.lsq_characteristic_strength.upper, study.calibration.target_strength_mpa,
                     v.lsq.weibull_modulus, v.intervals.lsq_weibull_modulus.lower,
                     v.intervals.lsq_weibull_modulus.upper, study.calibration.target_weibull_modulus);
    }
    std::fprintf(stdout, "calibrated study written to %s\n", out_path.string().c_str());
    return outcome.converged ? 0 : 1;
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
