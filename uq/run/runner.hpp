// Running a study (docs/model.md 7): for each point of the sweep grid and each particle size,
// N realizations of draw-field, carve, assign, crush, record; then the statistics.
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <stdexcept>
#include <string>
#include <vector>

#include "uq/run/console.hpp"
#include "uq/store/record.hpp"
#include "uq/study/study.hpp"
#include "uq/run/transport.hpp"
#include "uq/report/tables.hpp"
#include "uq/report/summary.hpp"

namespace rftdem::uq {

// Where a run stands, for a caller's own display (the Python interface's progress callback).
struct RunProgress {
    int stored = 0;  // realizations stored so far by this pass
    int total = 0;   // realizations this pass runs
    // The realization just stored; null for a heartbeat (the run is waiting for crushes).
    const RealizationRecord* record = nullptr;
};

// Thrown by run_study when RunOptions::progress asked it to stop. Every realization that finished
// is in the results file, so running the study again resumes it.
class RunStopped : public std::runtime_error {
  public:
    using std::runtime_error::runtime_error;
};

struct RunOptions {
    std::int64_t threads = -1;        // -1: the study's monte_carlo.threads
    std::filesystem::path output;     // empty: the study's own
    std::string version = "unknown";  // stored in the results file
    Console* console = nullptr;       // null: quiet
    Transport* transport = nullptr;   // null: serial
    // > 0: the time-step safety factor instead of the study's motion.time_step_safety, beyond
    // the schema's bound of 1. For verification only (a step above the stable limit must be
    // caught as an instability); no study file can set it.
    double time_step_safety_override = 0;
    // Optional: called on the thread that called run_study, before and after the scene is built
    // (packing, field factors), after every stored realization and at least every half second
    // while it waits for crushes. Returning false stops the run: no realization starts, the
    // crushes in progress are abandoned, and run_study throws RunStopped once the finished ones
    // are stored. Serial runs only (no transport of more than one rank: std::invalid_argument).
    std::function<bool(const RunProgress&)> progress;
};

struct StudyOutcome {
    std::vector<SweepPointSummary> summaries;  // rank 0 only
    std::vector<NamedValue> metrics;
    std::filesystem::path results_path;
    int realizations_run = 0;      // by this invocation (all ranks)
    int realizations_resumed = 0;  // found finished in the results file
    int realizations_reused = 0;   // copied from the study.reuse files by this invocation
    double wall_seconds = 0;
};

// Runs or resumes the study. Throws StudyError for bad input discovered late (an unknown
// kernel, say), std::runtime_error for a failed realization (the finished ones are kept).
StudyOutcome run_study(const Study& study, const RunOptions& options);

// Whether a results file's stored study text (`/study_text`) describes runs of `study`, so
// that run_study() would resume it rather than refuse it: the same study written by an earlier
// rftdem (keys added since at their defaults), or with other realization counts, sequential
// targets, estimator or low fidelity (which read or extend the same crushes).
bool describes_same_runs(const std::string& stored_text, const Study& study);

// Realization `realization`'s rotation of the particle when loading.random_orientation is set
// (row-major, uniform over all rotations), from the stream seed of its cell: the same for
// every size of the realization.
std::array<double, 9> loading_rotation(std::uint64_t seed, std::uint64_t realization);

// One crush: realization `realization` of cell `cell` (study_cells order), computed exactly as
// run_study computes it (the same record, bit for bit, but for wall_seconds), with no results
// file. Builds the scene of that cell's grid point only. Uses options.console and
// options.time_step_safety_override. Throws std::out_of_range for a cell outside the study or a
// negative realization, StudyError for a field the sampler refuses.
RealizationRecord crush_one(const Study& study, int cell, int realization,
                            const RunOptions& options = {});

// The checkpoints of a sequential Monte Carlo (docs/model.md 5): N_0 = realizations, then
// N_k+1 = min(max_realizations, ceil(1.5 N_k)); just N_0 when max_realizations is 0.
std::vector<int> checkpoints(const MonteCarloSection& mc);

}  // namespace rftdem::uq
