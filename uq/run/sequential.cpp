// The sequential Monte Carlo of run_study (docs/model.md 5): passes with growing caps until
// every cell meets its interval targets or reaches the largest N.
#include "uq/run/codec.hpp"
#include "uq/store/metrics.hpp"
#include "uq/run/pass.hpp"
#include "uq/run/realization.hpp"
#include "uq/stats/control_variate.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

namespace rftdem::uq {
namespace {

using namespace run_detail;

bool meets_targets(const MonteCarloSection& mc, const SweepPointSummary& s) {
    auto relative = [](const ConfidenceInterval& iv, double value) {
        return std::isfinite(iv.lower) && std::isfinite(iv.upper) && value > 0
                   ? 0.5 * iv.width() / value
                   : kNaN;
    };
    double ws = relative(s.intervals.lsq_characteristic_strength, s.lsq.characteristic_strength);
    double wm = relative(s.intervals.lsq_weibull_modulus, s.lsq.weibull_modulus);
    // With the control variate in use, its intervals are the cell's (docs/model.md 5.3).
    if (const auto cv = control_variate_from_metrics(s.metrics); cv && cv->used) {
        ws = relative(cv->controlled.characteristic_strength_interval,
                      cv->controlled.characteristic_strength);
        wm = relative(cv->controlled.weibull_modulus_interval, cv->controlled.weibull_modulus);
    }
    const bool strength_ok =
        mc.target_strength_half_width <= 0 || ws <= mc.target_strength_half_width;
    const bool modulus_ok = mc.target_modulus_half_width <= 0 || wm <= mc.target_modulus_half_width;
    return strength_ok && modulus_ok;
}

}  // namespace

std::vector<int> checkpoints(const MonteCarloSection& mc) {
    std::vector<int> out{static_cast<int>(mc.realizations)};
    while (mc.max_realizations > out.back())
        out.push_back(static_cast<int>(std::min<double>(static_cast<double>(mc.max_realizations),
                                                        std::ceil(1.5 * out.back()))));
    return out;
}

StudyOutcome run_study(const Study& study, const RunOptions& options) {
    if (options.progress && options.transport && options.transport->size() > 1)
        throw std::invalid_argument("run_study: a progress hook needs a serial run (one rank)");
    const auto& mc = study.monte_carlo;
    if (mc.max_realizations <= 0) return run_pass(study, options, {});
    // Sequential Monte Carlo. Every cell starts at the first checkpoint; after each pass the
    // cells whose intervals miss a target move to the next checkpoint. A decision depends
    // only on a cell's first N_k realizations (summarize caps them), so the result is the
    // same for any thread or rank count, and a resumed run replays the same decisions from
    // the records it finds (passes with nothing to run cost only the set-up).
    Console quiet(Console::Level::quiet);
    Console& console = options.console ? *options.console : quiet;
    const bool root = !options.transport || options.transport->rank() == 0;
    const auto steps = checkpoints(mc);
    const auto cells = study_cells(study);
    const auto grid = sweep_points(study);
    std::vector<Study> points_of;  // each cell's study (its grid point's)
    for (const auto& c : cells)
        points_of.push_back(grid[static_cast<std::size_t>(c.grid_point)].study);
    std::vector<int> level(cells.size(), 0), caps(cells.size(), steps.front());
    StudyOutcome total;
    const auto t0 = Clock::now();
    bool first_pass = true;
    double earlier_wall_s = 0;  // the time earlier invocations spent on the file
    for (;;) {
        StudyOutcome pass = run_pass(study, options, caps);
        if (first_pass)
            earlier_wall_s = value_of(pass.metrics, metric::run_total_wall_seconds, 0) -
                             value_of(pass.metrics, metric::run_wall_seconds, 0);
        total.results_path = pass.results_path;
        total.realizations_run += pass.realizations_run;
        // resumed: what the file held when this invocation began, i.e. before its first pass
        // (a later pass finds the earlier passes' crushes, which this invocation ran)
        if (first_pass) total.realizations_resumed = pass.realizations_resumed;
        first_pass = false;
        total.realizations_reused += pass.realizations_reused;
        // Rank 0 decides; the others learn the new caps.
        std::vector<char> bytes;
        if (root) {
            std::vector<int> moved;
            for (const auto& s : pass.summaries) {
                const auto k = static_cast<std::size_t>(s.sweep_point);
                // A homogeneous cell is one deterministic crush: nothing to grow.
                if (!is_random(points_of[k])) continue;
                if (!meets_targets(mc, s) && level[k] + 1 < static_cast<int>(steps.size()))
                    moved.push_back(s.sweep_point);
            }
            for (int k : moved)
                caps[static_cast<std::size_t>(k)] =
                    steps[static_cast<std::size_t>(++level[static_cast<std::size_t>(k)])];
            if (!moved.empty())
                console.info(fmt::format(
                    "checkpoint: {} of {} cell(s) miss their interval targets; they go on to "
                    "N = {}",
                    moved.size(), cells.size(), caps[static_cast<std::size_t>(moved.front())]));
            for (int c : caps) put(bytes, c);
            put<int>(bytes, moved.empty() ? 1 : 0);
            total.summaries = pass.summaries;
            total.metrics = pass.metrics;
        }
        if (options.transport) options.transport->broadcast(bytes);
        std::size_t pos = 0;
        for (auto& c : caps) c = take<int>(bytes, pos);
        if (take<int>(bytes, pos) == 1) break;
    }
    if (root) {
        // What stopped each cell: 1 its targets, 2 the largest N (targets missed), 0 nothing to
        // grow (a homogeneous cell: one deterministic crush).
        for (auto& s : total.summaries) {
            const bool met = meets_targets(mc, s);
            const bool field = is_random(points_of[static_cast<std::size_t>(s.sweep_point)]);
            s.metrics.push_back({metric::mc_stop_rule.name, !field ? 0.0 : met ? 1.0 : 2.0});
            s.metrics.push_back(
                {metric::mc_checkpoint_realizations.name,
                 static_cast<double>(caps[static_cast<std::size_t>(s.sweep_point)])});
        }
        // The counts and the time of this invocation are its passes' together, not the last
        // pass's; the total adds this invocation's time to the earlier invocations'.
        total.wall_seconds = seconds_since(t0);
        set_value(total.metrics, metric::run_wall_seconds, total.wall_seconds);
        set_value(total.metrics, metric::run_total_wall_seconds,
                  earlier_wall_s + total.wall_seconds);
        set_value(total.metrics, metric::run_realizations_run, total.realizations_run);
        set_value(total.metrics, metric::run_realizations_resumed, total.realizations_resumed);
        set_value(total.metrics, metric::run_realizations_reused, total.realizations_reused);
        ResultsStore::open(total.results_path, to_toml(study), options.version)
            .write_summaries(total.summaries, total.metrics);
    }
    total.wall_seconds = seconds_since(t0);
    return total;
}

}  // namespace rftdem::uq
