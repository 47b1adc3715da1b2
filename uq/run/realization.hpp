#pragma once
// Internal to uq/run/: one realization of one cell, and what every realization of a study
// shares (the packing, the particles, the field factors): built once per pass by
// build_shared(), read by crush_realization() and the control variate's field draws.
#include <chrono>
#include <cmath>
#include <functional>
#include <limits>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "dem/packing.hpp"
#include "dem/specimen.hpp"
#include "field/sampler.hpp"
#include "uq/run/runner.hpp"
#include "uq/store/results_store.hpp"

namespace rftdem::uq::run_detail {

using Clock = std::chrono::steady_clock;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

inline double seconds_since(Clock::time_point t0) {
    return std::chrono::duration<double>(Clock::now() - t0).count();
}

// "45s", "3m05s", "2h10m"; "?" for a time not known.
inline std::string format_duration(double s) {
    if (!std::isfinite(s) || s < 0) return "?";
    if (s < 60) return fmt::format("{:.0f}s", s);
    if (s < 3600)
        return fmt::format("{}m{:02d}s", static_cast<int>(s / 60), static_cast<int>(s) % 60);
    return fmt::format("{}h{:02d}m", static_cast<int>(s / 3600), static_cast<int>(s / 60) % 60);
}

// Seed of a grid point's random streams: the study seed (paired comparison, docs/model.md 1.3),
// or a hash of (seed, grid point) for independent streams.
std::uint64_t stream_seed(const Study& s, int grid_point);

// What decides a cell's crushes: its grid point's study with everything that does not enter a
// crush cleared, its streams' seed and its one size. Realization k of two cells with the same
// identity is the same crush, bit for bit.
std::string crush_identity(const Study& point, int grid_point, double diameter_mm);

// A homogeneous point (COV = 0) along a fixed direction is deterministic: it runs once.
int realizations_of(const Study& s);

// Thrown from a crush's progress hook to abandon it when the caller stops the run (not a
// std::exception, so no handler of real errors takes it for one).
struct AbandonedCrush {};

// The grid points that share a field factor have the same key.
std::string field_key(const Study& s);

// What every realization of a study shares. Built once per pass.
struct Shared {
    explicit Shared(std::size_t points) : sampler_of_point(points, nullptr) {}
    std::optional<dem::Packing> packing;
    std::vector<dem::Specimen> specimens;  // one per size, in the study's order
    std::map<std::string, std::unique_ptr<field::GaussianSampler>> samplers;  // by field_key
    std::vector<const field::GaussianSampler*> sampler_of_point;  // null: no field (COV 0)
};

// `only_point` >= 0: the field factor of that grid point only (a single crush needs no other).
Shared build_shared(const Study& study, const std::vector<SweepPoint>& points, Transport& net,
                    Console& console, int only_point = -1);

// One realization of one cell: its field, its bond properties, its crush, its record.
RealizationRecord crush_realization(
    const Cell& cell, const Study& ps, int realization, const Shared& shared,
    const RunOptions& options, const std::filesystem::path& results_path,
    const std::function<void(double, double, double)>& progress = {});

// The control variate's field draws still missing (docs/model.md 5.3): (grid point,
// realization) pairs.
std::vector<std::pair<int, int>> missing_draws(const std::vector<Cell>& cells,
                                               const std::vector<SweepPoint>& points,
                                               const std::set<std::pair<int, int>>& have);

// Draws the fields of `wanted` and returns each size's statistics, in `threads` threads.
std::vector<FieldDrawRecord> draw_fields(const Study& study, const std::vector<Cell>& cells,
                                         const std::vector<SweepPoint>& points,
                                         const Shared& shared,
                                         const std::vector<std::pair<int, int>>& wanted,
                                         const std::set<std::pair<int, int>>& have,
                                         std::int64_t threads);

// Field error estimates per cell; a pass that built no factor keeps what an earlier run
// recorded.
void add_field_metrics(std::vector<SweepPointSummary>& summaries, const std::vector<Cell>& cells,
                       const Shared& shared, const std::vector<SweepPointSummary>& prior);

}  // namespace rftdem::uq::run_detail
