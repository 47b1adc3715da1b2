// rftdem: the command. Exit codes: 0 success, 1 a run failed, 2 bad usage or bad input.
#include <CLI/CLI.hpp>
#include <cstdlib>

#include <fmt/format.h>

#include <cstdio>
#include <exception>
#include <memory>
#include <string>

#include "calibration/section.hpp"
#include "app/commands.hpp"
#include "rftdem_version.hpp"
#include "uq/store/results_store.hpp"
#include "uq/study/study.hpp"

namespace {

std::string version_text() {
    return fmt::format("rftdem {} (git {})", RFTDEM_VERSION, RFTDEM_GIT_REVISION);
}

}  // namespace

// The rank an MPI launcher gave this process (Open MPI, MPICH/Hydra, PMIx, Slurm), 0 when none.
static int launcher_rank() {
    for (const char* name : {"OMPI_COMM_WORLD_RANK", "PMI_RANK", "PMIX_RANK", "SLURM_PROCID"}) {
        if (const char* v = std::getenv(name); v && *v) return std::atoi(v);
    }
    return 0;
}

namespace {
int run_main(int argc, char** argv) {
    using rftdem::app::Options;
    rftdem::calibration::declare_section();  // [calibration] is calibration/'s
    CLI::App app{"rftdem: random-field DEM crushing studies with uncertainty quantification",
                 "rftdem"};
    app.set_version_flag("--version", version_text());
    app.require_subcommand(1, 1);
    app.fallthrough();

    Options opt;
    opt.version = version_text();
    bool quiet = false, verbose = false;
    app.add_flag("-q,--quiet", quiet, "print only errors and the final summary");
    app.add_flag("-v,--verbose", verbose, "print details of every step");

    auto* run = app.add_subcommand("run", "run a study: Monte Carlo crushing over its sweep grid");
    run->add_option("study", opt.study_path, "study file (TOML)")->required();
    run->add_option("--set", opt.overrides,
                    "override a key of the study file: section.key=value (repeatable)")
        ->allow_extra_args(false);
    run->add_option("-j,--threads", opt.threads, "worker threads (overrides monte_carlo.threads)")
        ->check(CLI::Range(0, 1024));
    run->add_option("-o,--output", opt.output, "results file (overrides study.output)");

    auto* calibrate = app.add_subcommand(
        "calibrate", "calibrate mean bond parameters to a target sigma_c and m (NLopt)");
    calibrate->add_option("study", opt.study_path, "calibration study file (TOML)")->required();
    calibrate
        ->add_option("--set", opt.overrides,
                     "override a key of the study file: section.key=value (repeatable)")
        ->allow_extra_args(false);
    calibrate->add_option("-o,--output", opt.output, "calibrated study file to write");
    calibrate
        ->add_option("-j,--threads", opt.threads,
                     "worker threads of every evaluation (overrides monte_carlo.threads)")
        ->check(CLI::Range(0, 1024));

    auto* field = app.add_subcommand("field", "draw random fields on the study's ball centres");
    field->add_option("study", opt.study_path, "study file (TOML)")->required();
    field
        ->add_option("--set", opt.overrides,
                     "override a key of the study file: section.key=value (repeatable)")
        ->allow_extra_args(false);
    field->add_option("-o,--output", opt.output,
                      "HDF5 file for the fields (default: <study>-field.h5)");
    field->add_option("-n,--draws", opt.draws, "realizations per sweep point")
        ->check(CLI::Range(1, 100000));
    field->add_flag("--no-vtk", opt.no_vtk, "do not write VTK files");

    auto* report = app.add_subcommand("report", "print the tables of a results file");
    report->add_option("results", opt.study_path, "results file (HDF5)")->required();
    report
        ->add_option("--format", opt.format, "text (tables), json (cells and realizations) or csv")
        ->check(CLI::IsMember({"text", "json", "csv"}));
    report
        ->add_option("--rows", opt.rows,
                     "with --format csv: one row per cell, realization or bond break")
        ->check(CLI::IsMember({"cells", "realizations", "breaks"}));
    report->add_flag("--cost", opt.cost,
                     "also the paired table: each sweep point against a reference point on the "
                     "same realizations "
                     "(strength ratio with its interval, seconds per crush)");
    report
        ->add_option("--reference", opt.reference,
                     "with --cost: the reference sweep point (default 0)")
        ->check(CLI::NonNegativeNumber);
    report->add_option("--low-fidelity", opt.low_fidelity,
                       "also the multi-fidelity table: a results file of the same study seed and "
                       "field crushed at a cheaper setting (docs/model.md 5), its strengths the "
                       "control variate of these");

    auto* check = app.add_subcommand("check", "validate a study file and print it in full");
    check->add_option("study", opt.study_path, "study file (TOML)")->required();
    check
        ->add_option("--set", opt.overrides,
                     "override a key of the study file: section.key=value (repeatable)")
        ->allow_extra_args(false);

    auto* schema = app.add_subcommand("schema", "print the study-file schema (Markdown)");

    try {
        app.parse(argc, argv);
    } catch (const CLI::CallForHelp& e) {
        return app.exit(e);
    } catch (const CLI::CallForAllHelp& e) {
        return app.exit(e);
    } catch (const CLI::CallForVersion& e) {
        return app.exit(e);
    } catch (const CLI::ParseError& e) {
        std::fprintf(stderr, "rftdem: %s\n\n", e.what());
        const CLI::App* failing = &app;
        for (const auto* sub : app.get_subcommands()) failing = sub;
        std::fprintf(stderr, "%s", failing->help().c_str());
        return 2;
    }

    opt.level = quiet ? rftdem::uq::Console::Level::quiet
                      : (verbose ? rftdem::uq::Console::Level::verbose
                                 : rftdem::uq::Console::Level::normal);
    std::unique_ptr<rftdem::uq::Transport> transport;
    // An error ends this process with `code`. Under several MPI ranks it ends them all: an error
    // met by one rank alone would otherwise leave the others waiting in a collective for ever
    // (and this one in MPI's finalisation), a job that never ends.
    const auto fail = [](rftdem::uq::Transport* net, const char* what, int code) {
        std::fprintf(stderr, "rftdem: error: %s\n", what);
        if (net && net->size() > 1) {
            std::fflush(nullptr);
            net->abort(code);
        }
        return code;
    };
    try {
        if (run->parsed() || calibrate->parsed()) {
            transport = rftdem::uq::make_transport(argc, argv);
            opt.transport = transport.get();
            // Only rank 0 talks; the others print warnings and errors only.
            if (transport->rank() != 0) opt.level = rftdem::uq::Console::Level::quiet;
        }
        // The commands that do not use MPI (check, report, field, schema), started by mpirun or
        // srun, would print (and field write) once per process: only the launcher's rank 0
        // does the work; the others leave at once (rank 0's exit status is the job's).
        if (!transport && launcher_rank() > 0) return 0;
        if (run->parsed()) return rftdem::app::run_command(opt);
        if (calibrate->parsed()) return rftdem::app::calibrate_command(opt);
        if (field->parsed()) return rftdem::app::field_command(opt);
        if (report->parsed()) return rftdem::app::report_command(opt);
        if (check->parsed()) return rftdem::app::check_command(opt);
        if (schema->parsed()) {
            std::fputs(rftdem::uq::schema_markdown().c_str(), stdout);
            return 0;
        }
    } catch (const rftdem::uq::InputError& e) {
        return fail(transport.get(), e.what(), 2);
    } catch (const rftdem::app::UsageError& e) {
        return fail(transport.get(), e.what(), 2);
    } catch (const std::exception& e) {
        return fail(transport.get(), e.what(), 1);
    }
    return 2;
}
}  // namespace

int main(int argc, char** argv) {
    const int code = run_main(argc, argv);
    if (rftdem::uq::hdf5_exit_cleanup_unsafe()) {  // uq/store/results_store.hpp
        std::fflush(nullptr);
        std::_Exit(code);
    }
    return code;
}
