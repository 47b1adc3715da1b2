#include "uq/run/runner.hpp"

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
namespace {

using Clock = std::chrono::steady_clock;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

double seconds_since(Clock::time_point t0) {
    return std::chrono::duration<double>(Clock::now() - t0).count();
}

std::string format_duration(double s) {
    if (!std::isfinite(s) || s < 0) return "?";
    if (s < 60) return fmt::format("{:.0f}s", s);
    if (s < 3600)
        return fmt::format("{}m{:02d}s", static_cast<int>(s / 60), static_cast<int>(s) % 60);
    return fmt::format("{}h{:02d}m", static_cast<int>(s / 3600), static_cast<int>(s / 60) % 60);
}

// ---- record codec for MPI: fixed little-endian layout of the plain fields ----
template <class T>
void put(std::vector<char>& out, const T& v) {
    const char* p = reinterpret_cast<const char*>(&v);
    out.insert(out.end(), p, p + sizeof(T));
}
template <class T>
T take(const std::vector<char>& in, std::size_t& pos) {
    if (pos + sizeof(T) > in.size()) throw std::runtime_error("truncated realization message");
    T v;
    std::memcpy(&v, in.data() + pos, sizeof(T));
    pos += sizeof(T);
    return v;
}
void put_vector(std::vector<char>& out, const std::vector<double>& v) {
    put<std::uint64_t>(out, v.size());
    for (double x : v) put(out, x);
}
std::vector<double> take_vector(const std::vector<char>& in, std::size_t& pos) {
    auto n = take<std::uint64_t>(in, pos);
    std::vector<double> v(n);
    for (auto& x : v) x = take<double>(in, pos);
    return v;
}

// A message starts with a tag: the codec's version for a record (so that ranks built from
// different sources refuse each other's messages instead of misreading them), -1 for an error.
// The fields are those of uq/store/record.hpp's lists, in their order.
constexpr int kCodecVersion = 2;

template <class Record>
void put_fields(std::vector<char>& out, const Record& r, const FieldColumns<Record>& columns) {
    columns.for_each([&](const auto& c) {
        using T = std::decay_t<decltype(c.get(r))>;
        if constexpr (std::is_same_v<T, bool>)
            put<std::uint8_t>(out, c.get(r) ? 1 : 0);
        else
            put<T>(out, c.get(r));
    });
}

template <class Record>
void take_fields(const std::vector<char>& in, std::size_t& pos, Record& r,
                 const FieldColumns<Record>& columns) {
    columns.for_each([&](const auto& c) {
        using T = std::decay_t<decltype(c.get(r))>;
        if constexpr (std::is_same_v<T, bool>)
            c.field(r) = take<std::uint8_t>(in, pos) != 0;
        else
            c.field(r) = take<T>(in, pos);
    });
}

std::vector<char> encode(const RealizationRecord& r) {
    std::vector<char> out;
    put<int>(out, kCodecVersion);
    put_fields(out, r, realization_columns());
    put_vector(out, r.curve_displacement_m);
    put_vector(out, r.curve_force_n);
    put<std::uint64_t>(out, r.breaks.size());
    for (const auto& b : r.breaks) put_fields(out, b, break_columns());
    return out;
}

RealizationRecord decode(const std::vector<char>& in) {
    RealizationRecord r;
    std::size_t pos = 0;
    const int version = take<int>(in, pos);
    if (version != kCodecVersion)
        throw std::runtime_error(
            fmt::format("a realization message of codec version {}, this rftdem speaks {}: "
                        "every MPI rank must run the same build",
                        version, kCodecVersion));
    take_fields(in, pos, r, realization_columns());
    r.curve_displacement_m = take_vector(in, pos);
    r.curve_force_n = take_vector(in, pos);
    r.breaks.resize(take<std::uint64_t>(in, pos));
    for (auto& b : r.breaks) take_fields(in, pos, b, break_columns());
    if (pos != in.size()) throw std::runtime_error("a realization message longer than its fields");
    return r;
}

// An error message travels as a record with sweep_point = -1 and the text in the curve.
std::vector<char> encode_error(const std::string& message) {
    std::vector<char> out;
    put<int>(out, -1);
    out.insert(out.end(), message.begin(), message.end());
    return out;
}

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

// Thrown from a crush's progress hook to abandon it when the caller stops the run (not a
// std::exception, so no handler of real errors takes it for one).
struct AbandonedCrush {};

struct Unit {
    int cell = 0;
    int realization = 0;
};

std::string field_key(const Study& s) {
    return fmt::format("{}|{}|{}|{}|{}|{}|{}", s.field.kernel, s.field.sof_m[0], s.field.sof_m[1],
                       s.field.sof_m[2], s.field.method, s.field.variance_error,
                       s.field.pointwise_variance_error);
}

}  // namespace

namespace {

// Whether a results file's stored study text describes runs of `study` (text `text`): an
// earlier rftdem's text without keys added since (at their defaults) is the same study, and
// so is the same study with fewer realizations, other sequential targets or another estimator
// (realization k is the same crush whatever their number: its stream is (seed, k)), which this
// run then extends.
// A fixed-N study that would keep fewer realizations than the file holds is not the same.
bool same_runs(const std::string& stored, const Study& study, const std::string& text) {
    try {
        Study old = parse_study(stored, study.source);
        auto most = [](const MonteCarloSection& m) {
            return std::max(m.realizations, m.max_realizations);
        };
        if (study.monte_carlo.max_realizations == 0 &&
            most(old.monte_carlo) > study.monte_carlo.realizations)
            return false;
        auto& o = old.monte_carlo;
        const auto& n = study.monte_carlo;
        o.realizations = n.realizations;
        o.max_realizations = n.max_realizations;
        o.target_strength_half_width = n.target_strength_half_width;
        o.target_modulus_half_width = n.target_modulus_half_width;
        // The estimator reads the same crushes (and adds field draws, which cost no crush).
        o.estimator = n.estimator;
        o.field_draws = n.field_draws;
        o.controls = n.controls;
        o.control_min_r2 = n.control_min_r2;
        // Crushes copied from other files are the crushes this study would run.
        old.study.reuse = study.study.reuse;
        return to_toml(old) == text;
    } catch (const std::exception&) {
        return false;  // unparsable: the store's own refusal says why
    }
}

}  // namespace

std::vector<int> checkpoints(const MonteCarloSection& mc) {
    std::vector<int> out{static_cast<int>(mc.realizations)};
    while (mc.max_realizations > out.back())
        out.push_back(static_cast<int>(std::min<double>(static_cast<double>(mc.max_realizations),
                                                        std::ceil(1.5 * out.back()))));
    return out;
}

namespace {

// The scene of a study: what every realization shares. Built once per pass.
struct Scene {
    explicit Scene(std::size_t points) : sampler_of_point(points, nullptr) {}
    std::optional<dem::Packing> packing;
    std::vector<dem::Specimen> specimens;  // one per size, in the study's order
    std::map<std::string, std::unique_ptr<field::GaussianSampler>> samplers;  // by field_key
    std::vector<const field::GaussianSampler*> sampler_of_point;  // null: no field (COV 0)
};

// `only_point` >= 0: the field factor of that grid point only (a single crush needs no other).
Scene build_scene(const Study& study, const std::vector<SweepPoint>& points, Transport& net,
                  Console& console, int only_point = -1) {
    const bool root = net.rank() == 0;
    Scene scene(points.size());
    const auto log = [&](const std::string& line) {
        if (root) console.detail(line);
    };
    // Rank 0 builds (or loads) the cached packing first, so ranks never race on the cache.
    if (root)
        scene.packing = dem::load_or_build_packing(packing_params(study), cache_dir(study), log);
    net.barrier();
    if (!root)
        scene.packing = dem::load_or_build_packing(packing_params(study), cache_dir(study), log);
    const dem::Packing& packing = *scene.packing;
    if (root)
        console.info(
            fmt::format("mother cube: {} balls, solid fraction {:.3f}, coordination {:.2f}",
                        packing.x.size(), packing.solid_fraction, packing.coordination_number));
    for (double d : study.specimen.diameters_mm) {
        scene.specimens.push_back(dem::carve(packing, d * 1e-3, study.specimen.bond_gap_ratio));
        if (root)
            console.info(fmt::format("particle d = {} mm: {} balls, {} bonds", d,
                                     scene.specimens.back().ball_count(),
                                     scene.specimens.back().bond_count()));
    }
    const field::PointSet cube = cube_points(packing);
    for (const auto& p : points) {
        if (!has_field(p.study) || (only_point >= 0 && p.index != only_point)) continue;
        const std::string key = field_key(p.study);
        auto it = scene.samplers.find(key);
        if (it == scene.samplers.end()) {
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
            it = scene.samplers.emplace(key, std::move(sampler)).first;
        }
        scene.sampler_of_point[static_cast<std::size_t>(p.index)] = it->second.get();
    }
    return scene;
}

}  // namespace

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

namespace {

// One realization of one cell: its field, its bond properties, its crush, its record.
RealizationRecord crush_realization(
    const Cell& cell, const Study& ps, int realization, const Scene& scene,
    const RunOptions& options, const std::filesystem::path& results_path,
    const std::function<void(double, double, double)>& progress = {}) {
    const auto start = Clock::now();
    RealizationRecord rec;
    rec.sweep_point = cell.index;
    rec.realization = realization;
    rec.seed = stream_seed(ps, cell.grid_point);
    rec.diameter_m = cell.diameter_m;
    const dem::Specimen& carved = scene.specimens[static_cast<std::size_t>(cell.size_index)];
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
        ps, base, scene.sampler_of_point[static_cast<std::size_t>(cell.grid_point)], rec.seed,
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
                                         const std::vector<SweepPoint>& points, const Scene& scene,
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
                const auto* sampler = scene.sampler_of_point[static_cast<std::size_t>(g)];
                if (!sampler) continue;
                cube_coefficients(ps, *sampler, stream_seed(ps, g), static_cast<std::uint64_t>(i),
                                  summary_stream(ps), normal, cube);
                for (std::size_t sz = 0; sz < n_sizes; ++sz) {
                    const Cell& c = cells[static_cast<std::size_t>(g) * n_sizes + sz];
                    if (have.count({c.index, i})) continue;
                    const dem::Specimen& sp = scene.specimens[sz];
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
                       const Scene& scene, const std::vector<SweepPointSummary>& prior) {
    for (auto& s : summaries) {
        const auto* sampler = scene.sampler_of_point[static_cast<std::size_t>(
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
        s.metrics.push_back({"field.mean_variance_error", rep.mean_variance_error});
        s.metrics.push_back(
            {"field.max_pointwise_variance_error", rep.max_pointwise_variance_error});
        s.metrics.push_back({"field.max_correlation_error", rep.max_correlation_error});
        s.metrics.push_back({"field.jitter", rep.jitter});
        s.metrics.push_back({"field.modes", static_cast<double>(rep.modes)});
        s.metrics.push_back({"field.setup_seconds", rep.setup_seconds});
    }
}

// One pass of a study: runs what is missing of each cell below its cap (caps by cell; empty:
// the study's own number), stores it, and summarises the capped records. The steps are the
// member functions, in the order run_pass() calls them.
class Pass {
  public:
    Pass(const Study& study, const RunOptions& options, const std::vector<int>& caps)
        : study_(study),
          options_(options),
          caps_(caps),
          console_(options.console ? *options.console : quiet_),
          net_(options.transport ? *options.transport : serial_),
          root_(net_.rank() == 0),
          study_text_(to_toml(study)),
          cells_(study_cells(study)),
          points_(sweep_points(study)) {
        outcome_.results_path = options.output.empty() ? study.output_path() : options.output;
    }

    // 1. Open the results store (rank 0) and learn what is already in it; every rank learns
    //    the finished (cell, realization) pairs and whether field draws are to be made.
    void open_store() {
        std::vector<char> done_bytes, draw_flag;
        if (root_) {
            store_.emplace(ResultsStore::open(
                outcome_.results_path, study_text_, options_.version,
                [&](const std::string& stored) { return same_runs(stored, study_, study_text_); }));
            prior_summaries_ = store_->summaries();
            prior_metrics_ = store_->study_metrics();
            for (const auto& r : store_->records()) done_.insert({r.sweep_point, r.realization});
            reuse_crushes();
            for (const auto& [c, r] : done_) {
                put(done_bytes, c);
                put(done_bytes, r);
            }
            done_.clear();
            for (const auto& d : store_->field_draws())
                drawn_.insert({d.sweep_point, d.realization});
            draws_to_do_ = missing_draws(cells_, points_, drawn_);
            put<int>(draw_flag, draws_to_do_.empty() ? 0 : 1);
        }
        net_.broadcast(draw_flag);
        std::size_t flag_pos = 0;
        need_draws_ = take<int>(draw_flag, flag_pos) == 1;
        net_.broadcast(done_bytes);
        for (std::size_t pos = 0; pos < done_bytes.size();) {
            const int c = take<int>(done_bytes, pos);
            const int r = take<int>(done_bytes, pos);
            done_.insert({c, r});
        }
        outcome_.realizations_resumed = static_cast<int>(done_.size()) - reused_;
        outcome_.realizations_reused = reused_;
    }

    // 2. What is left to run, realization-major: a run stopped early has every cell about
    //    equally advanced. Within a realization the largest particles come first (a crush's
    //    cost grows about as d^4), so the pass ends on its shortest crushes and the threads
    //    that finish first wait for seconds, not for a large particle's minutes. The order
    //    changes no result: each crush depends on its cell and realization alone.
    void list_pending() {
        int max_r = 0;
        for (const auto& c : cells_) max_r = std::max(max_r, cap_of(c));
        std::vector<const Cell*> by_size;
        for (const auto& c : cells_) by_size.push_back(&c);
        std::stable_sort(by_size.begin(), by_size.end(), [](const Cell* x, const Cell* y) {
            return x->diameter_m > y->diameter_m;
        });
        for (int r = 0; r < max_r; ++r)
            for (const Cell* c : by_size)
                if (r < cap_of(*c) && !done_.count({c->index, r}))
                    pending_.push_back({c->index, r});
        total_ = static_cast<int>(pending_.size());
        if (root_)
            console_.info(fmt::format(
                "study '{}': {} sweep point(s) x {} size(s), {} realization(s) to run{}",
                study_.study.name, points_.size(), study_.specimen.diameters_mm.size(), total_,
                done_.empty() ? ""
                              : fmt::format(", {} already in {}", done_.size(),
                                            outcome_.results_path.string())));
        // A caller that stops before anything starts keeps the file as it is.
        check_stop(true);
    }

    // 3. The scene, once per study: the mother cube, the particles, a field factor per kernel
    //    and SOF.
    void build() {
        scene_ = total_ > 0 || need_draws_ ? build_scene(study_, points_, net_, console_)
                                           : Scene(points_.size());
        // A stop asked for while the scene was built (a packing takes a minute) is heard here.
        check_stop(total_ > 0);
    }

    // 4. This rank's share and its threads. Each unit, in the pending order, goes to the rank
    //    with the least estimated work so far (a crush costs about d^4; ties to the lowest
    //    rank), the same deal on every rank. Dealt i mod R instead, a rank count that divides
    //    the units of a realization gives some ranks every large particle: with the campaign's
    //    crush lengths, 8 ranks reach 0.62 of the ideal dealt so and 0.75 dealt by cost
    //    (bench/uq/scale_projection.py).
    void share_work() {
        std::vector<std::pair<double, int>> load;  // (estimated work, rank), a min-heap
        for (int r = 0; r < net_.size(); ++r) load.emplace_back(0.0, r);
        const auto later = [](const auto& a, const auto& b) { return a > b; };
        std::make_heap(load.begin(), load.end(), later);
        for (const Unit& u : pending_) {
            std::pop_heap(load.begin(), load.end(), later);
            auto& [work, rank] = load.back();
            if (rank == net_.rank()) mine_.push_back(u);
            work += crush_cost(u);
            std::push_heap(load.begin(), load.end(), later);
        }
        threads_ = options_.threads >= 0 ? options_.threads : study_.monte_carlo.threads;
        if (threads_ <= 0) {
            const int hw = std::max(1u, std::thread::hardware_concurrency());
            threads_ = net_.size() > 1 ? 1 : hw;
        }
        draw_threads_ = threads_;
        threads_ = std::max<std::int64_t>(
            1, std::min<std::int64_t>(threads_, static_cast<std::int64_t>(mine_.size())));
    }

    // 5. Workers crush; rank 0 stores every record as it arrives (durable before the next),
    //    other ranks forward theirs. A failed crush stops the run (the finished ones are kept);
    //    so does the caller's progress hook.
    void crush_and_store() {
        workers_left_ = mine_.empty() ? 0 : static_cast<int>(threads_);
        // The crushes in progress join the progress line on a terminal and, at the console's
        // plain interval, in a log, so that a long crush is not minutes of silence.
        live_ = root_ && console_.level() != Console::Level::quiet;
        cost_total_ = cost_done_ = 0;
        for (const Unit& u : pending_) cost_total_ += crush_cost(u);
        status_.assign(static_cast<std::size_t>(threads_), {});
        last_line_ = fmt::format("[0/{}]", total_);
        std::vector<std::thread> pool;
        if (!mine_.empty())
            for (std::int64_t t = 0; t < threads_; ++t) pool.emplace_back([this] { work(); });
        coordinate();
        for (auto& t : pool) t.join();
        if (!first_error_.empty()) {
            const std::string kept =
                fmt::format("; {} finished realization(s) are kept in {}",
                            store_ ? store_->size() : 0, outcome_.results_path.string());
            if (net_.size() > 1) {
                console_.warn(first_error_ + kept);
                net_.abort(1);
            }
            throw std::runtime_error(first_error_ + kept);
        }
        if (stop_requested_ && stored_ < total_) {  // a request after the last one changes nothing
            record_stopped_time();
            throw RunStopped(
                fmt::format("stopped on request: {} finished realization(s) are kept in {}",
                            store_->size(), outcome_.results_path.string()));
        }
        outcome_.realizations_run = total_;
    }

    // 5b. The control variate's field draws: rank 0, after the crushes (cheap: a field draw
    //     each, no crush), stored in one write.
    void draw_control_fields() {
        if (root_ && !draws_to_do_.empty()) {
            const auto td = Clock::now();
            const auto new_draws =
                draw_fields(study_, cells_, points_, scene_, draws_to_do_, drawn_, draw_threads_);
            store_->append_field_draws(new_draws);
            console_.info(
                fmt::format("field draws for the control variate: {} statistics rows in {:.1f} s",
                            new_draws.size(), seconds_since(td)));
        }
        net_.barrier();
    }

    // 6. Summaries: the fits of each cell, its numerical errors, the run's time.
    StudyOutcome summarize_and_finish() {
        if (root_) {
            outcome_.summaries = summarize(study_, store_->records(), caps_, store_->field_draws());
            add_field_metrics(outcome_.summaries, cells_, scene_, prior_summaries_);
            outcome_.wall_seconds = seconds_since(t0_);
            // The total over every invocation that worked on this file (a resumed run adds its
            // own time); run.wall_seconds is this invocation's.
            outcome_.metrics = {
                {"run.wall_seconds", outcome_.wall_seconds},
                {"run.total_wall_seconds", earlier_wall_seconds() + outcome_.wall_seconds},
                {"run.realizations_run", static_cast<double>(outcome_.realizations_run)},
                {"run.realizations_resumed", static_cast<double>(outcome_.realizations_resumed)},
                {"run.realizations_reused", static_cast<double>(outcome_.realizations_reused)},
                {"run.ranks", static_cast<double>(net_.size())},
                {"run.threads_per_rank", static_cast<double>(threads_)},
                {"loading.plate_velocity_m_per_s", study_.loading.plate_velocity_m_per_s}};
            store_->write_summaries(outcome_.summaries, outcome_.metrics);
        }
        outcome_.wall_seconds = seconds_since(t0_);
        return outcome_;
    }

  private:
    // The realizations this pass runs of a cell.
    int cap_of(const Cell& c) const {
        const Study& ps = points_[static_cast<std::size_t>(c.grid_point)].study;
        if (caps_.empty() || !is_random(ps)) return realizations_of(ps);
        return caps_[static_cast<std::size_t>(c.index)];
    }

    // study.reuse (rank 0): every crush this pass would run that a listed file holds for a cell
    // of the same identity is copied into this file, as if run here (its wall time is the
    // original's), and counts as done.
    void reuse_crushes() {
        const auto own = std::filesystem::weakly_canonical(outcome_.results_path);
        std::map<std::string, int> cell_of;  // identity -> this study's cell
        for (const auto& c : cells_) {
            const auto& ps = points_[static_cast<std::size_t>(c.grid_point)].study;
            cell_of[crush_identity(
                ps, c.grid_point,
                study_.specimen.diameters_mm[static_cast<std::size_t>(c.size_index)])] = c.index;
        }
        for (const auto& path : study_.reuse_paths()) {
            std::error_code ec;
            if (std::filesystem::weakly_canonical(path, ec) == own)
                throw StudyError(fmt::format(
                    "{}: key 'study.reuse' = \"{}\": that is this study's own results file",
                    study_.source.string(), path.string()));
            if (!std::filesystem::exists(path))
                throw StudyError(fmt::format(
                    "{}: key 'study.reuse' = \"{}\": no such results file (run the study that "
                    "writes it first, or remove it from the list)",
                    study_.source.string(), path.string()));
            ResultsFile other;
            Study theirs;
            try {
                other = ResultsStore::read(path);
                theirs = parse_study(other.study_text, path);
            } catch (const std::exception& e) {
                throw StudyError(fmt::format("{}: key 'study.reuse' = \"{}\": {}",
                                             study_.source.string(), path.string(), e.what()));
            }
            const auto their_points = sweep_points(theirs);
            std::map<int, int> mine_of;  // their cell -> this study's
            for (const auto& c : study_cells(theirs)) {
                const auto& ps = their_points[static_cast<std::size_t>(c.grid_point)].study;
                const auto it = cell_of.find(crush_identity(
                    ps, c.grid_point,
                    theirs.specimen.diameters_mm[static_cast<std::size_t>(c.size_index)]));
                if (it != cell_of.end()) mine_of[c.index] = it->second;
            }
            int copied = 0;
            for (auto r : other.records) {
                const auto it = mine_of.find(r.sweep_point);
                if (it == mine_of.end()) continue;
                const auto& cell = cells_[static_cast<std::size_t>(it->second)];
                if (r.realization >= cap_of(cell) || done_.count({cell.index, r.realization}))
                    continue;
                r.sweep_point = cell.index;
                store_->append(r);
                done_.insert({cell.index, r.realization});
                ++copied;
            }
            reused_ += copied;
            if (copied > 0)
                console_.info(fmt::format("study '{}': {} crush(es) of {} cell(s) taken from {}",
                                          study_.study.name, copied, mine_of.size(),
                                          path.string()));
        }
    }

    // The wall time of the earlier invocations that worked on this file (0 for a new file).
    double earlier_wall_seconds() const {
        for (const auto& m : prior_metrics_)
            if (m.name == "run.total_wall_seconds") return m.value;
        return 0;
    }

    // A stopped pass writes no summaries, but its wall time joins the file's total, so that a
    // study run in several stopped and resumed invocations still reports what it cost.
    void record_stopped_time() {
        if (!root_ || !store_) return;
        try {
            store_->write_summaries(
                {}, {{"run.total_wall_seconds", earlier_wall_seconds() + seconds_since(t0_)},
                     {"run.stopped", 1.0}});
        } catch (const std::exception& e) {
            console_.warn(fmt::format("could not record the stopped run's time: {}", e.what()));
        }
    }

    void check_stop(bool applies) {
        if (root_ && applies && options_.progress &&
            !options_.progress(RunProgress{0, total_, nullptr})) {
            record_stopped_time();
            throw RunStopped(
                fmt::format("stopped on request: {} finished realization(s) are kept in {}",
                            done_.size(), outcome_.results_path.string()));
        }
    }

    // A worker thread: takes this rank's units in turn, crushes, queues the encoded record (or
    // the error) for the coordinator. On a terminal, its crush in progress (plate travel,
    // force against its running maximum) joins the progress line, so a long crush is not
    // minutes of silence.
    void work() {
        const std::size_t slot = next_slot_.fetch_add(1);
        while (!stop_.load()) {
            const std::size_t k = next_.fetch_add(1);
            if (k >= mine_.size()) break;
            const Unit u = mine_[k];
            const Cell& cell = cells_[static_cast<std::size_t>(u.cell)];
            std::function<void(double, double, double)> report;
            if (live_ || options_.progress)
                report = [this, slot, u](double ratio, double f, double fmax) {
                    if (abandon_.load()) throw AbandonedCrush{};
                    if (!live_) return;
                    std::lock_guard lock(status_mutex_);
                    status_[slot] =
                        fmt::format("{} r{} at {:.1f} % of d, F/Fmax {:.2f}",
                                    cells_[static_cast<std::size_t>(u.cell)].label, u.realization,
                                    100 * ratio, fmax > 0 ? f / fmax : 0.0);
                };
            std::vector<char> message;
            try {
                const RealizationRecord rec = crush_realization(
                    cell, points_[static_cast<std::size_t>(cell.grid_point)].study, u.realization,
                    scene_, options_, outcome_.results_path, report);
                message = encode(rec);
            } catch (const AbandonedCrush&) {
                continue;  // stopped on request: nothing to store, nothing failed
            } catch (const std::exception& e) {
                message = encode_error(fmt::format("realization {} of '{}' failed: {}",
                                                   u.realization, cell.label, e.what()));
                stop_.store(true);
            }
            {
                std::lock_guard lock(queue_mutex_);
                finished_.push_back(std::move(message));
            }
            queue_cv_.notify_one();
        }
        workers_left_.fetch_sub(1);
        queue_cv_.notify_one();
    }

    // What a crush costs, relative: about d^4 (d^3 balls, and steps that grow with d).
    double crush_cost(const Unit& u) const {
        const double d = cells_[static_cast<std::size_t>(u.cell)].diameter_m * 1e3;
        return d * d * d * d;
    }

    // Elapsed time, rate and ETA of the run so far; the ETA weighs what is left by the cost of
    // its crushes, so that the small particles finished first do not promise too early an end.
    std::string pace() const {
        const double elapsed = seconds_since(t0_);
        const double eta =
            cost_done_ > 0 ? elapsed / cost_done_ * (cost_total_ - cost_done_) : kNaN;
        return fmt::format("elapsed {}, {:.0f}/h, ETA {}", format_duration(elapsed),
                           elapsed > 0 ? 3600.0 * stored_ / elapsed : 0.0, format_duration(eta));
    }

    // Rank 0: finished crushes (or errors) from any rank, stored in one durable write: a
    // coordinator that receives records faster than one sync takes (many ranks, short crushes)
    // commits what has arrived at once instead of falling behind by a sync per record.
    void handle(const std::vector<std::vector<char>>& messages) {
        std::vector<RealizationRecord> batch;
        batch.reserve(messages.size());
        for (const auto& message : messages) {
            if (message.size() >= sizeof(int)) {
                int tag;
                std::memcpy(&tag, message.data(), sizeof(int));
                if (tag == -1) {
                    if (first_error_.empty())
                        first_error_.assign(message.begin() + sizeof(int), message.end());
                    ++stored_;  // counted so the coordinator does not wait for it
                    continue;
                }
            }
            batch.push_back(decode(message));
        }
        store_->append(batch);  // durable before the next are taken (crash-safe resume)
        for (const RealizationRecord& rec : batch) {
            ++stored_;
            cost_done_ += crush_cost(Unit{rec.sweep_point, rec.realization});
            last_line_ =
                fmt::format("[{}/{}] {} r{}: sigma = {:.2f} MPa ({:.1f} s)", stored_, total_,
                            cells_[static_cast<std::size_t>(rec.sweep_point)].label,
                            rec.realization, rec.crushing_strength_mpa, rec.wall_seconds);
            // In a log every stored crush has its line; the crushes in progress fill the gaps.
            console_.progress(last_line_ + "  " + pace(),
                              stored_ == total_ || !console_.is_terminal());
            if (options_.progress && !options_.progress(RunProgress{stored_, total_, &rec})) {
                stop_requested_ = true;  // at once: no worker takes another realization
                stop_.store(true);
                abandon_.store(true);
            }
        }
    }

    // The coordinator (this thread): rank 0 stores what its workers and the other ranks
    // finish; another rank forwards its workers' messages to rank 0.
    void coordinate() {
        bool aborting = false;
        while (true) {
            std::deque<std::vector<char>> batch;
            {
                std::unique_lock lock(queue_mutex_);
                queue_cv_.wait_for(lock,
                                   std::chrono::milliseconds(root_ && net_.size() > 1 ? 20 : 500),
                                   [&] { return !finished_.empty() || workers_left_.load() == 0; });
                batch.swap(finished_);
            }
            if (root_) {
                std::vector<std::vector<char>> arrived(std::make_move_iterator(batch.begin()),
                                                       std::make_move_iterator(batch.end()));
                std::vector<char> incoming;
                while (net_.try_receive(incoming)) arrived.push_back(std::move(incoming));
                if (!arrived.empty()) store(arrived);
            } else {
                for (auto& m : batch) net_.send_to_root(m);
            }
            if (live_ && batch.empty() && stored_ < total_) {
                std::string line = last_line_ + "  " + pace();
                std::lock_guard lock(status_mutex_);
                for (const auto& st : status_)
                    if (!st.empty()) line += " | " + st;
                console_.progress(line);
            }
            if (options_.progress && !stop_requested_ && stored_ < total_ &&
                !options_.progress(RunProgress{stored_, total_, nullptr}))
                stop_requested_ = true;
            if ((!first_error_.empty() || stop_requested_) && !aborting) {
                aborting = true;
                stop_.store(true);
                if (stop_requested_) abandon_.store(true);
            }
            const bool local_done = workers_left_.load() == 0 && [&] {
                std::lock_guard lock(queue_mutex_);
                return finished_.empty();
            }();
            if (!root_ && local_done) break;
            // After an error the other ranks are stopped by the caller (net_.abort): rank 0
            // does not wait for their crushes.
            if (root_ && local_done &&
                (stored_ >= total_ || (aborting && (net_.size() == 1 || !first_error_.empty()))))
                break;
        }
    }

    // handle(), with a failed store (a full disk, an I/O error) made the run's error: no worker
    // takes another realization, those in progress finish and are offered to the store in turn,
    // and the pass ends with the error once the threads have joined (an exception thrown here
    // would leave them running).
    void store(const std::vector<std::vector<char>>& messages) {
        const int before = stored_;
        try {
            handle(messages);
        } catch (const std::exception& e) {
            if (first_error_.empty())
                first_error_ = fmt::format("cannot store a finished realization: {}", e.what());
            // counted, as failed crushes are, so the coordinator does not wait for them
            stored_ = before + static_cast<int>(messages.size());
            stop_.store(true);
        }
    }

    const Clock::time_point t0_ = Clock::now();
    const Study& study_;
    const RunOptions& options_;
    const std::vector<int>& caps_;
    Console quiet_{Console::Level::quiet};
    Console& console_;
    SerialTransport serial_;
    Transport& net_;
    const bool root_;
    const std::string study_text_;
    const std::vector<Cell> cells_;
    const std::vector<SweepPoint> points_;
    StudyOutcome outcome_;

    // 1: what the file holds
    std::optional<ResultsStore> store_;
    std::vector<SweepPointSummary> prior_summaries_;  // an earlier run's numerical errors, kept
    std::vector<NamedValue> prior_metrics_;           // by a rerun that rebuilds no field
    std::set<std::pair<int, int>> done_, drawn_;      // (cell, realization) crushed / drawn
    std::vector<std::pair<int, int>> draws_to_do_;    // (grid point, realization), rank 0
    int reused_ = 0;                                  // of done_, copied from study.reuse
    bool need_draws_ = false;
    // 2-4: what is left, the scene, this rank's share
    std::vector<Unit> pending_, mine_;
    int total_ = 0;
    Scene scene_{0};
    std::int64_t threads_ = 1, draw_threads_ = 1;
    // 5: the workers and the coordinator
    std::mutex queue_mutex_, status_mutex_;
    std::condition_variable queue_cv_;
    std::deque<std::vector<char>> finished_;  // encoded records (or errors) of this rank
    std::atomic<std::size_t> next_{0}, next_slot_{0};
    std::atomic<bool> stop_{false};
    std::atomic<bool> abandon_{false};  // a stop on request: crushes in progress are abandoned
    std::atomic<int> workers_left_{0};
    bool live_ = false, stop_requested_ = false;
    std::vector<std::string> status_;
    std::string last_line_, first_error_;
    int stored_ = 0;
    double cost_total_ = 0, cost_done_ = 0;  // of this pass's crushes (crush_cost), all ranks
};

StudyOutcome run_pass(const Study& study, const RunOptions& options, const std::vector<int>& caps) {
    Pass pass(study, options, caps);
    pass.open_store();                   // 1. what the results file already holds
    pass.list_pending();                 // 2. what is left to run
    pass.build();                        // 3. packing, particles, field factors
    pass.share_work();                   // 4. this rank's realizations and threads
    pass.crush_and_store();              // 5. crush, store each record durably
    pass.draw_control_fields();          // 5b. the control variate's cheap field draws
    return pass.summarize_and_finish();  // 6. fits, errors, times into the file
}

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
    auto metric_of = [](const std::vector<NamedValue>& metrics, const std::string& name) {
        for (const auto& m : metrics)
            if (m.name == name) return m.value;
        return 0.0;
    };
    for (;;) {
        StudyOutcome pass = run_pass(study, options, caps);
        if (first_pass)
            earlier_wall_s = metric_of(pass.metrics, "run.total_wall_seconds") -
                             metric_of(pass.metrics, "run.wall_seconds");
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
            s.metrics.push_back({"mc.stop_rule", !field ? 0.0 : met ? 1.0 : 2.0});
            s.metrics.push_back(
                {"mc.checkpoint_realizations",
                 static_cast<double>(caps[static_cast<std::size_t>(s.sweep_point)])});
        }
        // The counts and the time of this invocation are its passes' together, not the last
        // pass's; the total adds this invocation's time to the earlier invocations'.
        total.wall_seconds = seconds_since(t0);
        auto set_metric = [&](const std::string& name, double value) {
            for (auto& m : total.metrics)
                if (m.name == name) m.value = value;
        };
        set_metric("run.wall_seconds", total.wall_seconds);
        set_metric("run.total_wall_seconds", earlier_wall_s + total.wall_seconds);
        set_metric("run.realizations_run", total.realizations_run);
        set_metric("run.realizations_resumed", total.realizations_resumed);
        set_metric("run.realizations_reused", total.realizations_reused);
        ResultsStore::open(total.results_path, to_toml(study), options.version)
            .write_summaries(total.summaries, total.metrics);
    }
    total.wall_seconds = seconds_since(t0);
    return total;
}

}  // namespace rftdem::uq

namespace rftdem::uq {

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
    const Scene scene = build_scene(study, points, alone, console, c.grid_point);
    const std::filesystem::path results =
        options.output.empty() ? study.output_path() : options.output;
    return crush_realization(c, points[static_cast<std::size_t>(c.grid_point)].study, realization,
                             scene, options, results);
}

}  // namespace rftdem::uq
