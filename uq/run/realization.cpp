// One realization of one cell (realization.hpp), the shared state it reads, and the public
// single crush and loading direction of runner.hpp.
#include "uq/run/realization.hpp"
#include "uq/store/metrics.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <type_traits>
#include <condition_variable>
#include <cstring>
#include <deque>
#include <functional>
#include <limits>
#include <map>
#include <mutex>
#include <set>
#include <thread>

#include "dem/crush.hpp"
#include "dem/packing.hpp"
#include "dem/specimen.hpp"
#include "field/sampler.hpp"
#include "uq/stats/control_variate.hpp"
#include "uq/store/results_store.hpp"
#include "uq/run/scene.hpp"
#include "uq/stats/size_effect.hpp"
#include "uq/stats/weibull.hpp"

namespace rftdem::uq {
namespace run_detail {

// Seed of a grid point's random streams: the study seed (paired comparison, docs/model.md 1.3),
// or a hash of (seed, grid point) for independent streams.
std::uint64_t stream_seed(const Study& s, int grid_point) {
    if (!s.monte_carlo.independent_streams) return s.study.seed;
    SplitMix64 mix(s.study.seed ^
                   (0x9e3779b97f4a7c15ULL * static_cast<std::uint64_t>(grid_point + 1)));
    return mix.next();
}

// What decides a cell's crushes: its grid point's study with everything that does not enter a
// crush cleared (labels, paths, the Monte Carlo counts, targets and estimator, the sweep, the
// calibration), its streams' seed and its one size. Realization k of two cells with the same
// identity is the same crush, bit for bit: the stream (seed, k) draws the same field for the
// same field settings, on the same particle carved from the same packing.
std::string crush_identity(const Study& point, int grid_point, double diameter_mm) {
    Study s;
    s.specimen = point.specimen;
    s.specimen.diameters_mm = {diameter_mm};
    s.specimen.cache_dir.clear();
    s.contact = point.contact;
    s.bond = point.bond;
    s.motion = point.motion;
    s.loading = point.loading;
    s.field = point.field;
    s.study.seed = stream_seed(point, grid_point);
    s.output.curves = point.output.curves;  // what a record holds
    s.output.breaks = point.output.breaks;
    return to_toml(s);
}

// A homogeneous point (COV = 0) along a fixed direction is deterministic: every
// realization would be the same crush, so it runs once.
int realizations_of(const Study& s) {
    return is_random(s) ? static_cast<int>(s.monte_carlo.realizations) : 1;
}

std::string field_key(const Study& s) {
    return fmt::format("{}|{}|{}|{}|{}|{}|{}", s.field.kernel, s.field.sof_m[0], s.field.sof_m[1],
                       s.field.sof_m[2], s.field.method, s.field.variance_error,
                       s.field.pointwise_variance_error);
}

// The shared of a study: what every realization shares. Built once per pass.

Shared build_shared(const Study& study, const std::vector<SweepPoint>& points, Transport& net,
                    Console& console, int only_point) {
    const bool root = net.rank() == 0;
    Shared shared(points.size());
    const auto log = [&](const std::string& line) {
        if (root) console.detail(line);
    };
    // Rank 0 builds (or loads) the cached packing first, so ranks never race on the cache.
    if (root)
        shared.packing = dem::load_or_build_packing(packing_params(study), cache_dir(study), log);
    net.barrier();
    if (!root)
        shared.packing = dem::load_or_build_packing(packing_params(study), cache_dir(study), log);
    const dem::Packing& packing = *shared.packing;
    if (root)
        console.info(
            fmt::format("mother cube: {} balls, solid fraction {:.3f}, coordination {:.2f}",
                        packing.x.size(), packing.solid_fraction, packing.coordination_number));
    for (double d : study.specimen.diameters_mm) {
        shared.specimens.push_back(dem::carve(packing, d * 1e-3, study.specimen.bond_gap_ratio));
        if (root)
            console.info(fmt::format("particle d = {} mm: {} balls, {} bonds", d,
                                     shared.specimens.back().ball_count(),
                                     shared.specimens.back().bond_count()));
    }
    const field::PointSet cube = cube_points(packing);
    for (const auto& p : points) {
        if (!has_field(p.study) || (only_point >= 0 && p.index != only_point)) continue;
        const std::string key = field_key(p.study);
        auto it = shared.samplers.find(key);
        if (it == shared.samplers.end()) {
            std::unique_ptr<field::GaussianSampler> sampler;
            try {
                sampler =
                    field::make_sampler(cube, kernel_spec(p.study), sampler_settings(p.study));
            } catch (const std::invalid_argument& e) {
                throw StudyError(fmt::format("{}: [field] of sweep point '{}': {}",
                                             study.source.string(), p.label(), e.what()));
            }
            if (root)
                console.info(fmt::format("field ({}): {}", p.label(), sampler->report().summary()));
            it = shared.samplers.emplace(key, std::move(sampler)).first;
        }
        shared.sampler_of_point[static_cast<std::size_t>(p.index)] = it->second.get();
    }
    return shared;
}

// One realization of one cell: its field, its bond properties, its crush, its record.
RealizationRecord crush_realization(const Cell& cell, const Study& ps, int realization,
                                    const Shared& shared, const RunOptions& options,
                                    const std::filesystem::path& results_path,
                                    const std::function<void(double, double, double)>& progress) {
    const auto start = Clock::now();
    RealizationRecord rec;
    rec.sweep_point = cell.index;
    rec.realization = realization;
    rec.seed = stream_seed(ps, cell.grid_point);
    rec.diameter_m = cell.diameter_m;
    const dem::Specimen& carved = shared.specimens[static_cast<std::size_t>(cell.size_index)];
    const dem::Specimen oriented =
        ps.loading.random_orientation
            ? dem::rotated(carved,
                           loading_rotation(rec.seed, static_cast<std::uint64_t>(realization)))
            : dem::Specimen{};
    const dem::Specimen& base = ps.loading.random_orientation ? oriented : carved;
    std::vector<double> coefficient, bond_coefficient;
    const bool vtk =
        ps.output.vtk &&
        (ps.output.vtk_select != "listed" ||
         std::find(ps.output.vtk_realizations.begin(), ps.output.vtk_realizations.end(),
                   double(realization)) != ps.output.vtk_realizations.end());
    const auto props = realization_properties(
        ps, base, shared.sampler_of_point[static_cast<std::size_t>(cell.grid_point)], rec.seed,
        static_cast<std::uint64_t>(realization), rec.field, vtk ? &coefficient : nullptr,
        ps.output.breaks ? &bond_coefficient : nullptr);
    std::filesystem::path vtk_dir;
    if (vtk) {
        vtk_dir = ps.output.vtk_dir.empty()
                      ? results_path.parent_path() / (results_path.stem().string() + "-vtk")
                      : std::filesystem::path(ps.output.vtk_dir);
        vtk_dir /= fmt::format("cell{:03d}", cell.index);
        if (realization != 0) vtk_dir += fmt::format("-r{}", realization);
        std::filesystem::create_directories(vtk_dir);
    }
    dem::CrushSettings settings = crush_settings(ps, cell.diameter_m, vtk_dir);
    if (options.time_step_safety_override > 0)
        settings.time_step_safety = options.time_step_safety_override;
    settings.progress = progress;
    dem::CrushResult result;
    if (vtk) {
        dem::Specimen with_coefficient = base;
        with_coefficient.coefficient = coefficient;
        result = dem::crush(with_coefficient, material(ps), props, settings);
    } else {
        result = dem::crush(base, material(ps), props, settings);
    }
    // Only the failures asked for: a crush that ended otherwise leaves no series behind.
    if (vtk && ps.output.vtk_select == "failures" && !result.failed_by_drop) {
        std::error_code ignored;  // a series left behind is harmless, a crush lost is not
        std::filesystem::remove_all(vtk_dir, ignored);
    }
    rec.crushing_force_n = result.peak_force_n;
    rec.crushing_strength_mpa = result.crushing_strength_mpa;
    rec.displacement_at_peak_m = result.displacement_at_peak_m;
    rec.bonds_total = result.bonds_total;
    rec.bonds_broken_tension = result.bonds_broken_tension;
    rec.bonds_broken_shear = result.bonds_broken_shear;
    rec.time_step_s = result.time_step_s;
    rec.steps = result.steps;
    rec.failed_by_drop = result.failed_by_drop;
    if (ps.output.curves) {
        rec.curve_displacement_m = std::move(result.curve_displacement_m);
        rec.curve_force_n = std::move(result.curve_force_n);
    }
    if (ps.output.breaks) {
        rec.breaks.reserve(result.breaks.size());
        for (const auto& b : result.breaks) {
            BreakRecord br;
            br.step = b.step;
            br.time_s = b.time_s;
            br.plate_displacement_m = b.plate_displacement_m;
            br.x_m = b.x;
            br.y_m = b.y;
            br.z_m = b.z;
            br.tension = b.tension;
            br.coefficient =
                b.bond >= 0 && static_cast<std::size_t>(b.bond) < bond_coefficient.size()
                    ? bond_coefficient[static_cast<std::size_t>(b.bond)]
                    : std::nan("");
            rec.breaks.push_back(br);
        }
    }
    rec.wall_seconds = seconds_since(start);
    return rec;
}

// The control variate's field draws still missing (docs/model.md 5.3): (grid point,
// realization) for realizations [0, field_draws) of each grid point whose study asks for them
// and has a field, where some size of that grid point lacks the draw.
std::vector<std::pair<int, int>> missing_draws(const std::vector<Cell>& cells,
                                               const std::vector<SweepPoint>& points,
                                               const std::set<std::pair<int, int>>& have) {
    std::set<std::pair<int, int>> out;
    for (const auto& c : cells) {
        const Study& ps = points[static_cast<std::size_t>(c.grid_point)].study;
        if (ps.monte_carlo.estimator != "control_variate" || !has_field(ps)) continue;
        for (int i = 0; i < ps.monte_carlo.field_draws; ++i)
            if (!have.count({c.index, i})) out.insert({c.grid_point, i});
    }
    return {out.begin(), out.end()};
}

// Draws the fields of `wanted` (one cube draw serves every size of its grid point) and returns
// each size's statistics, in `threads` threads. Deterministic: a draw depends only on its
// stream, whatever thread computes it.
std::vector<FieldDrawRecord> draw_fields(const Study& study, const std::vector<Cell>& cells,
                                         const std::vector<SweepPoint>& points,
                                         const Shared& shared,
                                         const std::vector<std::pair<int, int>>& wanted,
                                         const std::set<std::pair<int, int>>& have,
                                         std::int64_t threads) {
    const std::size_t n_sizes = study.specimen.diameters_mm.size();
    std::vector<std::vector<FieldDrawRecord>> per_thread(static_cast<std::size_t>(threads));
    std::atomic<std::size_t> next{0};
    std::atomic<bool> failed{false};
    std::string error;
    std::mutex error_mutex;
    auto work = [&](std::size_t t) {
        std::vector<double> normal, cube, balls;
        try {
            for (std::size_t k; !failed.load() && (k = next.fetch_add(1)) < wanted.size();) {
                const auto [g, i] = wanted[k];
                const Study& ps = points[static_cast<std::size_t>(g)].study;
                const auto* sampler = shared.sampler_of_point[static_cast<std::size_t>(g)];
                if (!sampler) continue;
                cube_coefficients(ps, *sampler, stream_seed(ps, g), static_cast<std::uint64_t>(i),
                                  summary_stream(ps), normal, cube);
                for (std::size_t sz = 0; sz < n_sizes; ++sz) {
                    const Cell& c = cells[static_cast<std::size_t>(g) * n_sizes + sz];
                    if (have.count({c.index, i})) continue;
                    const dem::Specimen& sp = shared.specimens[sz];
                    balls.resize(sp.ball_count());
                    for (std::size_t b = 0; b < balls.size(); ++b)
                        balls[b] = cube[static_cast<std::size_t>(sp.mother_index[b])];
                    const auto st = control_statistics(balls, sp.z, c.diameter_m);
                    per_thread[t].push_back({c.index, i, st[0], st[1], st[2], st[3]});
                }
            }
        } catch (const std::exception& e) {
            std::lock_guard lock(error_mutex);
            if (error.empty()) error = e.what();
            failed.store(true);
        }
    };
    std::vector<std::thread> pool;
    for (std::size_t t = 0; t < per_thread.size(); ++t) pool.emplace_back(work, t);
    for (auto& t : pool) t.join();
    if (!error.empty())
        throw std::runtime_error("field draws for the control variate failed: " + error);
    std::vector<FieldDrawRecord> out;
    for (auto& v : per_thread) out.insert(out.end(), v.begin(), v.end());
    return out;
}

// Field error estimates per cell (its grid point's factor, shared by its sizes). A pass that
// built no factor keeps what an earlier run recorded.
void add_field_metrics(std::vector<SweepPointSummary>& summaries, const std::vector<Cell>& cells,
                       const Shared& shared, const std::vector<SweepPointSummary>& prior) {
    for (auto& s : summaries) {
        const auto* sampler = shared.sampler_of_point[static_cast<std::size_t>(
            cells[static_cast<std::size_t>(s.sweep_point)].grid_point)];
        if (!sampler) {
            for (const auto& p : prior)
                if (p.sweep_point == s.sweep_point)
                    for (const auto& m : p.metrics)
                        if (m.name.rfind("field.", 0) == 0 &&
                            std::none_of(s.metrics.begin(), s.metrics.end(),
                                         [&](const NamedValue& x) { return x.name == m.name; }))
                            s.metrics.push_back(m);
            continue;
        }
        const auto& rep = sampler->report();
        s.metrics.push_back({metric::field_mean_variance_error.name, rep.mean_variance_error});
        s.metrics.push_back(
            {metric::field_max_pointwise_variance_error.name, rep.max_pointwise_variance_error});
        s.metrics.push_back({metric::field_max_correlation_error.name, rep.max_correlation_error});
        s.metrics.push_back({metric::field_jitter.name, rep.jitter});
        s.metrics.push_back({metric::field_modes.name, static_cast<double>(rep.modes)});
        s.metrics.push_back({metric::field_setup_seconds.name, rep.setup_seconds});
    }
}

}  // namespace run_detail

using namespace run_detail;

// Realization k's loading direction: a rotation uniform over SO(3) (a uniform unit quaternion,
// Shoemake's construction), from a stream of its own (seed, k), apart from the field's.
std::array<double, 9> loading_rotation(std::uint64_t seed, std::uint64_t realization) {
    SplitMix64 mix(seed ^ 0x6f7269656e74ULL ^ (0x9e3779b97f4a7c15ULL * (realization + 1)));
    mix.next();
    const double u1 = mix.uniform_open(), u2 = mix.uniform_open(), u3 = mix.uniform_open();
    constexpr double kTwoPi = 6.283185307179586;
    const double a = std::sqrt(1 - u1), b = std::sqrt(u1);
    const double w = a * std::sin(kTwoPi * u2), x = a * std::cos(kTwoPi * u2),
                 y = b * std::sin(kTwoPi * u3), z = b * std::cos(kTwoPi * u3);
    return {1 - 2 * (y * y + z * z), 2 * (x * y - w * z),     2 * (x * z + w * y),
            2 * (x * y + w * z),     1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
            2 * (x * z - w * y),     2 * (y * z + w * x),     1 - 2 * (x * x + y * y)};
}

RealizationRecord crush_one(const Study& study, int cell, int realization,
                            const RunOptions& options) {
    const auto cells = study_cells(study);
    if (cell < 0 || static_cast<std::size_t>(cell) >= cells.size())
        throw std::out_of_range(
            fmt::format("cell {} is not in the study (it has {})", cell, cells.size()));
    if (realization < 0)
        throw std::out_of_range(fmt::format("realization {} is negative", realization));
    Console quiet(Console::Level::quiet);
    Console& console = options.console ? *options.console : quiet;
    SerialTransport alone;
    const Cell& c = cells[static_cast<std::size_t>(cell)];
    const auto points = sweep_points(study);
    const Shared shared = build_shared(study, points, alone, console, c.grid_point);
    const std::filesystem::path results =
        options.output.empty() ? study.output_path() : options.output;
    return crush_realization(c, points[static_cast<std::size_t>(c.grid_point)].study, realization,
                             shared, options, results);
}

}  // namespace rftdem::uq
