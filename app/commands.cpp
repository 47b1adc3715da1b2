#include "app/commands.hpp"

#include <fmt/format.h>

#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <ctime>
#include <fmt/ranges.h>
#include <filesystem>
#include <optional>

#include "calibration/calibrate.hpp"
#include "calibration/calibrated_study.hpp"
#include "calibration/monte_carlo.hpp"
#include "uq/study/paths.hpp"
#include "uq/run/field_export.hpp"
#include "uq/report/multi_fidelity.hpp"
#include "uq/report/report_format.hpp"
#include "uq/store/results_store.hpp"
#include "uq/run/runner.hpp"
#include "uq/study/study.hpp"

namespace rftdem::app {
using calibration::interval_text;
int check_command(const Options& opt) {
    const uq::Study study = uq::load_study(opt.study_path, opt.overrides);
    uq::Console console(opt.level);
    const auto points = uq::sweep_points(study);
    console.info(
        fmt::format("{}: valid study '{}': {} sweep point(s) x {} size(s) x {} realization(s)",
                    opt.study_path, study.study.name, points.size(),
                    study.specimen.diameters_mm.size(), study.monte_carlo.realizations));
    std::fputs(uq::to_toml(study).c_str(), stdout);
    return 0;
}

namespace {
volatile std::sig_atomic_t stop_signal = 0;
extern "C" void on_stop_signal(int sig) { stop_signal = sig; }

// The low fidelity of a multi-fidelity study: the study with its monte_carlo.low_fidelity keys
// set, low_fidelity_ratio times as many realizations and no estimator or stopping rule of its
// own. Checked before any crush, so that a key that would change the fields fails at once.
uq::Study low_fidelity_study(const Options& opt, const uq::Study& high) {
    const auto& mc = high.monte_carlo;
    std::vector<std::string> keys = opt.overrides;
    keys.insert(keys.end(), mc.low_fidelity.begin(), mc.low_fidelity.end());
    const auto most = std::max(mc.realizations, mc.max_realizations);
    keys.push_back("monte_carlo.low_fidelity=[]");
    keys.push_back(fmt::format(
        "monte_carlo.realizations={}",
        static_cast<std::int64_t>(std::ceil(mc.low_fidelity_ratio * static_cast<double>(most)))));
    keys.push_back("monte_carlo.max_realizations=0");
    keys.push_back("monte_carlo.target_strength_half_width=0");
    keys.push_back("monte_carlo.target_modulus_half_width=0");
    keys.push_back("monte_carlo.estimator=\"plain\"");
    uq::Study low;
    try {
        low = uq::load_study(opt.study_path, keys);
    } catch (const uq::StudyError& e) {
        throw UsageError(fmt::format("{}: the low fidelity (monte_carlo.low_fidelity = [{}]): {}",
                                     opt.study_path, fmt::join(mc.low_fidelity, ", "), e.what()));
    }
    if (const std::string why = uq::fidelity_difference(high, low); !why.empty())
        throw UsageError(fmt::format("{}: monte_carlo.low_fidelity: {}", opt.study_path, why));
    return low;
}

struct LoadedResults {
    uq::ResultsFile file;
    uq::Study study;
};

// A results file and the study it was written by, or a UsageError naming the file.
LoadedResults load_results(const std::string& path, uq::Console::Level level) {
    std::error_code ec;
    if (!std::filesystem::exists(path, ec))
        throw UsageError(fmt::format("{}: results file not found", path));
    if (!std::filesystem::is_regular_file(path, ec))
        throw UsageError(
            fmt::format("{}: is not a regular file (a folder, FIFO or device), so it "
                        "is no results file",
                        path));
    LoadedResults out;
    try {
        out.file = uq::ResultsStore::read(path);
    } catch (const std::runtime_error& e) {
        throw UsageError(e.what());
    }
    if (out.file.marked_open_for_writing && level != uq::Console::Level::quiet)
        std::fprintf(stderr,
                     "note: %s is marked open for writing (a run is writing it, or one was "
                     "killed): h5ls and h5py without swmr=True refuse it until the run is "
                     "resumed, or until `h5clear -s %s` clears the mark once no run writes it\n",
                     path.c_str(), path.c_str());
    try {
        out.study = uq::parse_study(out.file.study_text, path);
    } catch (const uq::StudyError& e) {
        throw UsageError(
            fmt::format("{}: the stored study text does not parse with this rftdem ({}): {}", path,
                        out.file.rftdem_version, e.what()));
    }
    return out;
}

// The multi-fidelity table of a study's crushes and its low fidelity's. Throws
// std::invalid_argument when they do not pair (uq/report/multi_fidelity.hpp).
std::string fidelity_table(const uq::Study& high, const std::vector<uq::RealizationRecord>& records,
                           const LoadedResults& low) {
    return uq::multi_fidelity_table(
        uq::multi_fidelity(high, records, low.study, low.file.records,
                           {static_cast<int>(high.monte_carlo.bootstrap_resamples),
                            high.monte_carlo.confidence, high.study.seed}));
}

}  // namespace

int run_command(const Options& opt) {
    const uq::Study study = uq::load_study(opt.study_path, opt.overrides);
    std::optional<uq::Study> low;
    if (!study.monte_carlo.low_fidelity.empty()) low = low_fidelity_study(opt, study);
    uq::Console console(opt.level);
    uq::RunOptions run;
    run.threads = opt.threads;
    if (!opt.output.empty()) run.output = opt.output;
    run.version = opt.version;
    run.console = &console;
    run.transport = opt.transport;
    // A serial run stops cleanly on SIGINT or SIGTERM: the crushes in progress are abandoned,
    // every finished one stays in the file with this invocation's wall time, and the same
    // command resumes. (Under MPI the launcher owns the signals; a killed run resumes too, but
    // its time is not counted.)
    const bool serial = !opt.transport || opt.transport->size() == 1;
    if (serial) {
        stop_signal = 0;
        std::signal(SIGINT, on_stop_signal);
        std::signal(SIGTERM, on_stop_signal);
        run.progress = [](const uq::RunProgress&) { return stop_signal == 0; };
    }
    uq::StudyOutcome outcome, low_outcome;
    try {
        outcome = uq::run_study(study, run);
        if (low) {
            run.output = uq::low_fidelity_path(outcome.results_path);
            console.info(fmt::format("the low fidelity ({}), {} realization(s) per cell, into {}",
                                     fmt::join(study.monte_carlo.low_fidelity, ", "),
                                     low->monte_carlo.realizations, run.output.string()));
            low_outcome = uq::run_study(*low, run);
        }
    } catch (const uq::RunStopped& e) {
        console.warn(fmt::format("{} ({}); run the same command to resume", e.what(),
                                 stop_signal == SIGINT ? "SIGINT" : "SIGTERM"));
        return 128 + (stop_signal != 0 ? static_cast<int>(stop_signal) : SIGTERM);
    }
    if (serial) {
        std::signal(SIGINT, SIG_DFL);
        std::signal(SIGTERM, SIG_DFL);
    }
    if (opt.transport && opt.transport->rank() != 0) return 0;
    // The summary is the result: printed even with --quiet.
    std::fputs("\n", stdout);
    std::fputs(uq::summary_table(outcome.summaries).c_str(), stdout);
    std::fputs("\n", stdout);
    std::fputs(uq::error_table(outcome.summaries).c_str(), stdout);
    if (const std::string cv = uq::control_variate_table(outcome.summaries); !cv.empty())
        std::fputs(("\n" + cv).c_str(), stdout);
    int status = 0;
    if (low) {
        try {
            const LoadedResults high = load_results(outcome.results_path.string(), opt.level);
            const LoadedResults lf = load_results(low_outcome.results_path.string(), opt.level);
            const std::string table = fidelity_table(study, high.file.records, lf);
            std::fprintf(stdout, "\n%s", table.c_str());
        } catch (const std::invalid_argument& e) {
            console.warn(fmt::format("error: no multi-fidelity estimate: {}", e.what()));
            status = 1;
        }
    }
    const std::string reused =
        outcome.realizations_reused > 0
            ? fmt::format(", {} taken from study.reuse", outcome.realizations_reused)
            : std::string();
    std::fprintf(stdout, "\n%d realization(s) run, %d resumed%s, %.1f s; results in %s\n",
                 outcome.realizations_run, outcome.realizations_resumed, reused.c_str(),
                 outcome.wall_seconds, outcome.results_path.string().c_str());
    if (low)
        std::fprintf(stdout, "low fidelity: %d realization(s) run, %d resumed, %.1f s; in %s\n",
                     low_outcome.realizations_run, low_outcome.realizations_resumed,
                     low_outcome.wall_seconds, low_outcome.results_path.string().c_str());
    const auto missing = uq::cells_without_fit(study, outcome.summaries);
    for (const auto& m : missing) console.warn("error: " + m);
    return missing.empty() ? status : 1;
}

namespace {
void write_text_atomically(const std::filesystem::path& path, const std::string& text) {
    // checked again at the end of a search: the rename would replace whatever is there now
    uq::check_output_path(path, "calibrated study file");
    const auto tmp = path.string() + ".tmp";
    std::FILE* f = std::fopen(tmp.c_str(), "w");
    if (!f) throw UsageError(fmt::format("{}: cannot be written", tmp));
    const bool ok = std::fputs(text.c_str(), f) >= 0;
    if (std::fclose(f) != 0 || !ok) {
        std::remove(tmp.c_str());  // a full disk: nothing half-written is left beside the target
        throw std::runtime_error(
            fmt::format("{}: write failed; {} is unchanged", tmp, path.string()));
    }
    std::filesystem::rename(tmp, path);
}

std::string today() {
    const std::time_t t = std::time(nullptr);
    char buf[32];
    std::strftime(buf, sizeof buf, "%Y-%m-%d", std::gmtime(&t));
    return buf;
}

}  // namespace

int calibrate_command(const Options& opt) {
    const uq::Study study = uq::load_study(opt.study_path, opt.overrides);
    calibration::validate_calibration_study(study);
    const auto& c = calibration::section(study);
    uq::Console console(opt.level);
    const bool root = !opt.transport || opt.transport->rank() == 0;
    const std::filesystem::path source = opt.study_path;
    const std::filesystem::path stem = source.parent_path() / source.stem();
    std::filesystem::path out_path = stem.string() + "-calibrated.toml";
    if (!c.output.empty())
        out_path = std::filesystem::path(c.output).is_relative() ? source.parent_path() / c.output
                                                                 : std::filesystem::path(c.output);
    if (!opt.output.empty()) out_path = opt.output;
    // before the search, not after it: a folder, a device or a link here would lose its result
    uq::check_output_path(out_path, "calibrated study file");
    std::filesystem::path work = stem.string() + "-calibration";
    if (!c.work_dir.empty())
        work = std::filesystem::path(c.work_dir).is_relative() ? source.parent_path() / c.work_dir
                                                               : std::filesystem::path(c.work_dir);
    // The evaluations' results files go there from the first one on.
    {
        std::error_code ec;
        std::filesystem::create_directories(work, ec);
        if (ec)
            throw uq::InputError(fmt::format("calibration.work_dir: cannot create {}: {}",
                                             work.string(), ec.message()));
    }

    uq::RunOptions run;
    run.threads = opt.threads;
    run.version = opt.version;
    run.transport = opt.transport;
    uq::Console inner(uq::Console::Level::quiet);
    run.console = opt.level == uq::Console::Level::verbose ? &console : &inner;
    std::string stages;
    for (double n : c.stage_realizations)
        stages += (stages.empty() ? "" : ", ") + fmt::format("{}", n);
    console.info(fmt::format(
        "calibrating '{}' ({} route, varying {}) to sigma_c = {} MPa, m = {} at d = {} mm; "
        "realizations per stage [{}], at most {} evaluations; runs kept in {}",
        study.study.name, c.route, fmt::join(c.parameters, ", "), c.target_strength_mpa,
        c.target_weibull_modulus, study.specimen.diameters_mm.front(), stages, c.max_evaluations,
        work.string()));
    const auto started = std::chrono::steady_clock::now();
    const auto outcome =
        calibration::calibrate(study, calibration::monte_carlo_simulator(run, work), &console);
    const double search_seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
    // The calibrated study: fresh seeds and the validation size, so that running it is the
    // validation (and `rftdem run` on it resumes the validation this command ran).
    const auto made = calibration::calibrated_study(
        study, outcome, out_path, {opt.study_path, opt.version, today(), search_seconds, work});
    const uq::Study& calibrated = made.study;
    const std::string& header = made.header;
    const int crushes = made.crushes;
    const auto& b = outcome.best.statistics;
    if (root) {
        // The validation writes the calibrated study's results file. One left by an earlier
        // calibration holds the validation of the set this one replaces: it is kept under
        // another name, not mixed in and not in the way.
        const auto validation_file = out_path.parent_path() / calibrated.study.output;
        std::error_code ec;
        if (std::filesystem::is_regular_file(validation_file, ec)) {
            bool stale = true;
            try {
                stale =
                    uq::ResultsStore::read(validation_file).study_text != uq::to_toml(calibrated);
            } catch (const std::exception&) {
            }
            if (stale) {
                auto kept = validation_file;
                kept.replace_extension(".previous.h5");
                std::filesystem::rename(validation_file, kept, ec);
                if (ec)
                    throw uq::InputError(fmt::format(
                        "{} holds the validation of an earlier calibrated set and cannot "
                        "be moved to {}: {}",
                        validation_file.string(), kept.string(), ec.message()));
                console.warn(
                    fmt::format("{} held the validation of the earlier calibrated set; kept as {}",
                                validation_file.string(), kept.string()));
            }
        }
        std::filesystem::create_directories(work);
        auto rows = outcome.history;
        rows.push_back(outcome.best);  // the result, last (rescaled_from >= 0: not run itself)
        write_text_atomically(work / "history.csv", calibration::history_csv(study, rows));
        auto table = calibration::history_table(study, outcome);
        table.rftdem_version = opt.version;
        uq::write_table_file(work / "calibration.h5", table);
        write_text_atomically(out_path, header + uq::to_toml(calibrated));
    }
    if (opt.transport) opt.transport->barrier();

    uq::StudyOutcome checked;
    if (c.validation_realizations > 0) {
        console.info(fmt::format("validating on fresh seeds: {} realizations of {}",
                                 calibrated.monte_carlo.realizations, out_path.string()));
        const uq::Study reread = uq::load_study(out_path);
        run.output.clear();
        checked = uq::run_study(reread, run);
    }
    if (!root) return 0;

    std::fputs("\n", stdout);
    std::fprintf(stdout, "%-4s %-5s %-4s  %-40s  %-22s  %-20s  %6s  %6s\n", "eval", "stage", "N",
                 "variables", "sigma_c MPa [95 %]", "m [95 %]", "ML m", "s");
    for (std::size_t k = 0; k < outcome.history.size(); ++k) {
        const auto& e = outcome.history[k];
        std::string p;
        for (std::size_t i = 0; i < e.variables.size(); ++i)
            p += fmt::format("{}{}={:.4g}", i ? " " : "", c.parameters[i], e.variables[i]);
        if (c.route == "similarity") p += fmt::format(" scale={:.4g}", e.scale);
        const auto& st = e.statistics;
        std::fprintf(stdout, "%-4zu %-5d %-4d  %-40s  %-22s  %-20s  %6.2f  %6.0f%s\n", k, e.stage,
                     e.realizations, p.c_str(),
                     interval_text(st.characteristic_strength_mpa, st.strength_interval).c_str(),
                     interval_text(st.weibull_modulus, st.modulus_interval).c_str(),
                     st.mle_weibull_modulus, st.seconds, e.met ? "  met" : "");
    }
    if (outcome.best.rescaled_from >= 0)
        std::fprintf(stdout,
                     "%-4s %-5d %-4d  %-40s  %-22s  %-20s  %6.2f  %6s  (evaluation %d rescaled)\n",
                     "=>", outcome.best.stage, outcome.best.realizations,
                     fmt::format("scale={:.5g}", outcome.best.scale).c_str(),
                     interval_text(b.characteristic_strength_mpa, b.strength_interval).c_str(),
                     interval_text(b.weibull_modulus, b.modulus_interval).c_str(),
                     b.mle_weibull_modulus, "", outcome.best.rescaled_from);
    std::fprintf(stdout, "\nstopped: %s; %s (%d crushes, %.0f s)\nchanged: %s\n",
                 outcome.stop_reason.c_str(),
                 outcome.converged ? "both targets inside the final intervals" : "targets NOT met",
                 crushes, search_seconds, outcome.changes.c_str());
    bool validated = true;
    if (!checked.summaries.empty()) {
        const auto& v = checked.summaries.front();
        const bool s_in = v.intervals.lsq_characteristic_strength.contains(c.target_strength_mpa);
        const bool m_in = v.intervals.lsq_weibull_modulus.contains(c.target_weibull_modulus);
        validated = s_in && m_in;
        std::fprintf(
            stdout,
            "validation on fresh seeds (%d realizations): sigma_c = %s MPa (target %.2f%s), m = %s "
            "(target %.2f%s), ML m = %.2f\n",
            v.realizations,
            interval_text(v.lsq.characteristic_strength, v.intervals.lsq_characteristic_strength)
                .c_str(),
            c.target_strength_mpa, s_in ? ", inside" : ", OUTSIDE",
            interval_text(v.lsq.weibull_modulus, v.intervals.lsq_weibull_modulus).c_str(),
            c.target_weibull_modulus, m_in ? ", inside" : ", OUTSIDE", v.mle.weibull_modulus);
    }
    std::fprintf(stdout, "calibrated study written to %s; history in %s and %s\n",
                 out_path.string().c_str(), (work / "history.csv").string().c_str(),
                 (work / "calibration.h5").string().c_str());
    if (checked.summaries.empty())
        std::fprintf(stdout, "validate it on fresh seeds (%lld realizations): rftdem run %s\n",
                     static_cast<long long>(calibrated.monte_carlo.realizations),
                     out_path.string().c_str());
    return outcome.converged && validated ? 0 : 1;
}

int field_command(const Options& opt) {
    const uq::Study study = uq::load_study(opt.study_path, opt.overrides);
    uq::Console console(opt.level);
    uq::FieldRunOptions fo;
    fo.version = opt.version;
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
    const LoadedResults loaded = load_results(opt.study_path, opt.level);
    const uq::ResultsFile& file = loaded.file;
    const uq::Study& study = loaded.study;
    const auto summaries = file.summaries.empty()
                               ? uq::summarize(study, file.records, {}, file.field_draws)
                               : file.summaries;
    std::string cost;  // computed first: a bad --reference fails before any output
    if (opt.cost) {
        try {
            cost = uq::cost_table(study, file.records, opt.reference);
        } catch (const std::invalid_argument& e) {
            throw UsageError(fmt::format("{}: {}", opt.study_path, e.what()));
        }
    }
    // Likewise a low-fidelity file that cannot pair fails first: the one named, or the one a
    // multi-fidelity study writes beside its results.
    std::string low_path = opt.low_fidelity;
    if (low_path.empty() && !study.monte_carlo.low_fidelity.empty()) {
        low_path = uq::low_fidelity_path(opt.study_path).string();
        std::error_code ec;
        if (!std::filesystem::exists(low_path, ec)) {
            if (opt.level != uq::Console::Level::quiet)
                std::fprintf(stderr,
                             "note: the study names a low fidelity, but %s is not there (run the "
                             "study to make it); no multi-fidelity table\n",
                             low_path.c_str());
            low_path.clear();
        }
    }
    std::string fidelity;
    if (!low_path.empty()) {
        const LoadedResults low = load_results(low_path, opt.level);
        try {
            fidelity = fidelity_table(study, file.records, low);
        } catch (const std::invalid_argument& e) {
            throw UsageError(
                fmt::format("{} with the low fidelity {}: {}", opt.study_path, low_path, e.what()));
        }
    }
    if (opt.format != "text") {
        uq::ReportInput in{opt.study_path, study.study.name, file.rftdem_version,
                           &summaries,     &file.records,    &file.study_metrics};
        const std::string text = opt.format == "json"         ? uq::report_json(in)
                                 : opt.rows == "realizations" ? uq::report_csv_realizations(in)
                                 : opt.rows == "breaks"       ? uq::report_csv_breaks(in)
                                                              : uq::report_csv_cells(in);
        std::fputs(text.c_str(), stdout);
        return 0;
    }
    std::fprintf(stdout, "%s: study '%s', %zu realization(s), written by %s\n\n",
                 opt.study_path.c_str(), study.study.name.c_str(), file.records.size(),
                 file.rftdem_version.c_str());
    std::fputs(uq::summary_table(summaries).c_str(), stdout);
    std::fputs("\n", stdout);
    std::fputs(uq::error_table(summaries).c_str(), stdout);
    if (const std::string cv = uq::control_variate_table(summaries); !cv.empty())
        std::fputs(("\n" + cv).c_str(), stdout);
    if (const std::string cracks = uq::crack_table(file.records, summaries); !cracks.empty()) {
        std::fputs("\n", stdout);
        std::fputs(cracks.c_str(), stdout);
    }
    for (const auto& m : file.study_metrics)
        std::fprintf(stdout, "%s = %g\n", m.name.c_str(), m.value);
    if (!cost.empty()) std::fputs(("\n" + cost).c_str(), stdout);
    if (!fidelity.empty()) std::fputs(("\n" + fidelity).c_str(), stdout);
    return 0;
}

}  // namespace rftdem::app
