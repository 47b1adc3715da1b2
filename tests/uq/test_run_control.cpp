// run_study's progress hook (a caller's display, and its way to stop a run) and crush_one (one
// crush as a run computes it), on the 700-ball study of tests/app/studies/tiny.toml: four crushes
// of a 0.4 mm particle in about a second.
#include <catch2/catch.hpp>

#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include "dem/specimen.hpp"
#include "scratch_folder.hpp"
#include "uq/store/record.hpp"
#include "uq/store/results_store.hpp"
#include "uq/run/runner.hpp"
#include "uq/study/study.hpp"

using namespace rftdem::uq;
namespace fs = std::filesystem;

namespace {

struct Scratch : testing::ScratchFolder {
    Scratch() : testing::ScratchFolder("rftdem_test_run_control") {}
};

// One thread, so that a stop after the first stored crush leaves the others unfinished.
Study tiny(const fs::path& folder) {
    return parse_study(R"([specimen]
side_mm = 0.6
ball_count = 700
diameters_mm = [0.4]
cache_dir = "cache"
[field]
cov = 0.5
sof_m = 2e-4
[loading]
plate_velocity_m_per_s = 0.2
[monte_carlo]
realizations = 4
bootstrap_resamples = 100
threads = 1
)",
                       folder / "tiny.toml");
}

// Every column, the curve and the breaks, bit for bit; wall_seconds only when asked (a
// recomputed crush has another).
void require_same(const RealizationRecord& a, const RealizationRecord& b, bool wall_time) {
    realization_columns().for_each([&](const auto& c) {
        if (std::string(c.name) == "wall_seconds" && !wall_time) return;
        INFO(c.name);
        CHECK(c.get(a) == c.get(b));
    });
    CHECK(a.curve_displacement_m == b.curve_displacement_m);
    CHECK(a.curve_force_n == b.curve_force_n);
    REQUIRE(a.breaks.size() == b.breaks.size());
    for (std::size_t k = 0; k < a.breaks.size(); ++k)
        break_columns().for_each([&](const auto& c) {
            INFO(c.name << " of break " << k);
            const auto x = c.get(a.breaks[k]), y = c.get(b.breaks[k]);
            CHECK((x == y || (x != x && y != y)));  // NaN coefficients compare equal here
        });
}

}  // namespace

TEST_CASE("run_study's progress hook and crush_one: each stored realization once, the same records",
          "[runner]") {
    Scratch dir;
    const Study study = tiny(dir.path);
    RunOptions hooked;
    hooked.output = dir.path / "hooked.h5";
    std::vector<int> stored;
    int before = 0;
    hooked.progress = [&](const RunProgress& p) {
        CHECK(p.total == 4);
        if (p.record)
            stored.push_back(p.stored);
        else if (p.stored == 0)
            ++before;
        return true;
    };
    const auto outcome = run_study(study, hooked);
    CHECK(outcome.realizations_run == 4);
    CHECK(before >= 1);  // once before the first crush (and heartbeats while it waits)
    CHECK(stored == std::vector<int>{1, 2, 3, 4});

    // A crush on its own (no hook, no file) is the hooked run's row: the hook changes nothing,
    // and crush_one computes what the run computes.
    const auto records = ResultsStore::read(hooked.output).records;
    REQUIRE(records.size() == 4);
    for (int r : {0, 3})
        require_same(crush_one(study, 0, r), records[static_cast<std::size_t>(r)], false);
    CHECK_THROWS_AS(crush_one(study, 1, 0), std::out_of_range);
    CHECK_THROWS_AS(crush_one(study, 0, -1), std::out_of_range);
}

// A crush's cost grows about as d^4, so a pass that ended on a large particle would leave the
// other threads waiting for its minutes. One thread stores the crushes in the order they start:
// realization by realization, and within one the larger particle first, whatever the order of
// specimen.diameters_mm.
TEST_CASE("run_study: within a realization the larger particle is crushed first", "[runner]") {
    Scratch dir;
    Study study = tiny(dir.path);
    study.specimen.diameters_mm = {0.3, 0.4};
    study.monte_carlo.realizations = 2;
    RunOptions options;
    options.output = dir.path / "order.h5";
    std::vector<std::pair<int, double>> order;  // (realization, d in mm) as stored
    options.progress = [&](const RunProgress& p) {
        if (p.record)
            order.emplace_back(p.record->realization, std::round(p.record->diameter_m * 1e4) / 10);
        return true;
    };
    run_study(study, options);
    const std::vector<std::pair<int, double>> expected{{0, 0.4}, {0, 0.3}, {1, 0.4}, {1, 0.3}};
    CHECK(order == expected);
}

TEST_CASE("run_study: a stop keeps the finished realizations and the rerun resumes them",
          "[runner]") {
    Scratch dir;
    const Study study = tiny(dir.path);
    RunOptions options;
    options.output = dir.path / "stopped.h5";
    options.progress = [](const RunProgress& p) { return p.record == nullptr; };
    REQUIRE_THROWS_AS(run_study(study, options), RunStopped);
    const auto kept = ResultsStore::read(options.output).records;
    // One thread: the first crush is stored, the one in progress at the request may finish
    // (too short to reach a progress call) or be abandoned; no later one starts.
    REQUIRE(kept.size() >= 1);
    REQUIRE(kept.size() <= 2);
    // The stopped invocation's time is in the file (a run in several invocations reports its
    // whole cost), and it says it stopped.
    auto metric = [](const std::vector<NamedValue>& ms, const std::string& name) {
        for (const auto& m : ms)
            if (m.name == name) return m.value;
        return -1.0;
    };
    const auto stopped = ResultsStore::read(options.output).study_metrics;
    const double first = metric(stopped, "run.total_wall_seconds");
    CHECK(first > 0);
    CHECK(metric(stopped, "run.stopped") == 1.0);

    RunOptions again;
    again.output = options.output;
    const auto outcome = run_study(study, again);
    CHECK(outcome.realizations_resumed == static_cast<int>(kept.size()));
    CHECK(outcome.realizations_run == 4 - static_cast<int>(kept.size()));
    const auto resumed = ResultsStore::read(options.output);
    // The total is the stopped invocation's time plus the rerun's (its own passes' time, at
    // most the whole call's).
    const double total = metric(resumed.study_metrics, "run.total_wall_seconds");
    CHECK(total > first);
    CHECK(total <= first + outcome.wall_seconds + 1e-9);
    CHECK(metric(resumed.study_metrics, "run.stopped") == -1.0);
    const auto& all = resumed.records;
    REQUIRE(all.size() == 4);
    // Not recomputed: the kept rows are there unchanged, their wall time included.
    for (const auto& k : kept) require_same(all[static_cast<std::size_t>(k.realization)], k, true);
}

TEST_CASE("run_study: a stop before the first crush runs nothing", "[runner]") {
    Scratch dir;
    const Study study = tiny(dir.path);
    RunOptions options;
    options.output = dir.path / "none.h5";
    int calls = 0;
    options.progress = [&](const RunProgress&) { return ++calls > 1; };
    REQUIRE_THROWS_AS(run_study(study, options), RunStopped);
    CHECK(calls == 1);
    CHECK(ResultsStore::read(options.output).records.empty());
}

TEST_CASE(
    "run_study with study.reuse: the same cell's crushes are copied, bit for bit what a run "
    "computes; any other setting reuses nothing",
    "[runner]") {
    Scratch dir;
    // Study A: two COVs at two sizes.
    const std::string common = R"([loading]
plate_velocity_m_per_s = 0.2
[monte_carlo]
realizations = 3
bootstrap_resamples = 100
threads = 1
)";
    const Study a = parse_study(common + R"([study]
seed = 5
[specimen]
side_mm = 0.6
ball_count = 700
cache_dir = "cache"
diameters_mm = [0.4, 0.3]
[field]
sof_m = 2e-4
[[sweep]]
key = "field.cov"
values = [0.5, 0.3]
)",
                                dir.path / "a.toml");
    RunOptions oa;
    oa.output = dir.path / "a.h5";
    REQUIRE(run_study(a, oa).realizations_run == 12);
    const auto a_records = ResultsStore::read(oa.output).records;  // cell = 2 x cov + size

    // Study B: two SOFs at COV 0.5 and the smaller size only; its SOF 2e-4 cell is A's
    // (COV 0.5, 0.3 mm) cell, index 1, written in another order of keys and cells.
    const std::string b_text = common + R"([study]
seed = 5
reuse = ["a.h5"]
[specimen]
side_mm = 0.6
ball_count = 700
cache_dir = "cache"
diameters_mm = [0.3]
[field]
cov = 0.5
[[sweep]]
key = "field.sof_m"
values = [1e-4, 2e-4]
)";
    const Study b = parse_study(b_text, dir.path / "b.toml");
    RunOptions ob;
    ob.output = dir.path / "b.h5";
    const auto outcome = run_study(b, ob);
    CHECK(outcome.realizations_reused == 3);
    CHECK(outcome.realizations_run == 3);  // only the SOF 1e-4 cell is crushed
    const auto b_records = ResultsStore::read(ob.output).records;
    REQUIRE(b_records.size() == 6);
    for (int r = 0; r < 3; ++r) {
        const auto& copied = b_records[static_cast<std::size_t>(3 + r)];
        CHECK(copied.sweep_point == 1);
        require_same(copied, a_records[static_cast<std::size_t>(3 + r)], true);
    }

    // The copy is what B computes without it: the identity claims nothing more than the truth.
    Study b_alone = parse_study(b_text, dir.path / "b.toml", {"study.reuse=[]"});
    RunOptions alone;
    alone.output = dir.path / "b_alone.h5";
    CHECK(run_study(b_alone, alone).realizations_reused == 0);
    const auto computed = ResultsStore::read(alone.output).records;
    REQUIRE(computed.size() == 6);
    for (std::size_t k = 0; k < 6; ++k) require_same(b_records[k], computed[k], false);

    // A rerun of B resumes its own file and copies nothing more.
    const auto again = run_study(b, ob);
    CHECK(again.realizations_run == 0);
    CHECK(again.realizations_reused == 0);
    CHECK(again.realizations_resumed == 6);

    // Any setting that enters a crush (the plate speed, the seed) makes another cell.
    for (const std::string& change :
         {std::string("loading.plate_velocity_m_per_s=0.25"), std::string("study.seed=6")}) {
        INFO(change);
        Study c = parse_study(b_text, dir.path / "b.toml", {change});
        c.sweeps.clear();
        set_numeric(c, "field.sof_m", 2e-4);
        c.monte_carlo.realizations = 1;
        RunOptions oc;
        oc.output = dir.path / ("c_" + std::to_string(change.size()) + ".h5");
        const auto o = run_study(c, oc);
        CHECK(o.realizations_reused == 0);
        CHECK(o.realizations_run == 1);
    }

    // A missing file and the study's own file are refused before anything runs.
    Study missing = parse_study(b_text, dir.path / "b.toml", {"study.reuse=[\"none.h5\"]"});
    RunOptions om;
    om.output = dir.path / "m.h5";
    CHECK_THROWS_WITH(run_study(missing, om),
                      Catch::Contains("study.reuse") && Catch::Contains("no such results file"));
    Study self = parse_study(b_text, dir.path / "b.toml", {"study.reuse=[\"b.h5\"]"});
    CHECK_THROWS_WITH(run_study(self, ob), Catch::Contains("this study's own results file"));
}

TEST_CASE("loading.random_orientation: a uniform rotation per realization, the same at every size",
          "[runner]") {
    // Each draw is a proper rotation (orthonormal rows, determinant +1, to round-off).
    // Uniform over all rotations means the loading axis in the particle's frame (the matrix's
    // third row) is uniform on the sphere: each component has mean 0 and E[z^2] = 1/3. Over
    // 20,000 draws the mean's standard error is 0.577/sqrt(2e4) = 0.004 and that of the mean
    // square 0.298/sqrt(2e4) = 0.0021 (the variance of z^2 is 1/5 - 1/9); 5 of them each.
    const int n = 20000;
    double mean[3] = {0, 0, 0}, square[3] = {0, 0, 0};
    for (int k = 0; k < n; ++k) {
        const auto r = loading_rotation(73, static_cast<std::uint64_t>(k));
        for (int i = 0; i < 3; ++i)
            for (int j = 0; j < 3; ++j) {
                double d = 0;
                for (int c = 0; c < 3; ++c) d += r[3 * i + c] * r[3 * j + c];
                REQUIRE(std::abs(d - (i == j ? 1.0 : 0.0)) < 1e-12);
            }
        const double det = r[0] * (r[4] * r[8] - r[5] * r[7]) - r[1] * (r[3] * r[8] - r[5] * r[6]) +
                           r[2] * (r[3] * r[7] - r[4] * r[6]);
        REQUIRE(std::abs(det - 1) < 1e-12);
        for (int c = 0; c < 3; ++c) {
            mean[c] += r[6 + c] / n;
            square[c] += r[6 + c] * r[6 + c] / n;
        }
    }
    for (int c = 0; c < 3; ++c) {
        CHECK(std::abs(mean[c]) < 5 * 0.004);
        CHECK(std::abs(square[c] - 1.0 / 3) < 5 * 0.0021);
    }
    // A realization's rotation depends on (seed, realization) only: every size gets the same.
    CHECK(loading_rotation(73, 5) == loading_rotation(73, 5));
    CHECK(loading_rotation(73, 5) != loading_rotation(73, 6));
    CHECK(loading_rotation(73, 5) != loading_rotation(74, 5));

    // A homogeneous particle loaded along random directions is no longer one deterministic
    // crush: every realization runs, and its arrangement of balls against the plates differs.
    Scratch dir;
    Study study = tiny(dir.path);
    study.field.cov = 0;
    study.loading.random_orientation = true;
    study.monte_carlo.realizations = 3;
    RunOptions options;
    options.output = dir.path / "oriented.h5";
    CHECK(run_study(study, options).realizations_run == 3);
    const auto records = ResultsStore::read(options.output).records;
    REQUIRE(records.size() == 3);
    CHECK(records[0].crushing_strength_mpa != records[1].crushing_strength_mpa);
    CHECK(records[1].crushing_strength_mpa != records[2].crushing_strength_mpa);
    // Turning the particle keeps its bonds' lengths (a rigid rotation).
    const auto r = loading_rotation(1, 0);
    rftdem::dem::Specimen sp;
    sp.x = {0.0, 1e-4, -3e-5};
    sp.y = {0.0, 2e-5, 7e-5};
    sp.z = {0.0, -4e-5, 1e-5};
    sp.radius = {4e-5, 3e-5, 3.5e-5};
    const auto turned = rftdem::dem::rotated(sp, r);
    for (std::size_t i = 0; i < 3; ++i)
        for (std::size_t j = 0; j < 3; ++j) {
            auto dist = [](const rftdem::dem::Specimen& s, std::size_t a, std::size_t b) {
                return std::hypot(s.x[a] - s.x[b], s.y[a] - s.y[b], s.z[a] - s.z[b]);
            };
            CHECK(std::abs(dist(turned, i, j) - dist(sp, i, j)) < 1e-12 * 1e-4);
        }
    CHECK(turned.radius == sp.radius);
}

TEST_CASE("run_study with checkpoints: the counts of a run are its passes' together", "[runner]") {
    // A cell that misses its target grows 4 -> 6 in two passes: a fresh run runs 6 and resumes
    // none, and the file says so (not the last pass's 2 run and 4 "resumed").
    Scratch scratch;
    Study s = tiny(scratch.path);
    s.specimen.bond_gap_ratio = 0.05;  // the tiny cube needs its near pairs bonded
    s.monte_carlo.max_realizations = 6;
    s.monte_carlo.target_strength_half_width = 1e-4;  // never met at N <= 6
    RunOptions o;
    o.output = scratch.path / "sequential.h5";
    const StudyOutcome out = run_study(s, o);
    const ResultsFile file = ResultsStore::read(o.output);
    CHECK(file.records.size() == 6);
    CHECK(out.realizations_run == 6);
    CHECK(out.realizations_resumed == 0);
    auto metric = [&](const std::string& name) {
        for (const auto& m : file.study_metrics)
            if (m.name == name) return m.value;
        FAIL("no metric " << name);
        return 0.0;
    };
    CHECK(metric("run.realizations_run") == 6);
    CHECK(metric("run.realizations_resumed") == 0);
    // a fresh run's total is this invocation's time: the passes together, not the last one's
    // (within 2 %: the two are taken at slightly different moments of the last write)
    CHECK(metric("run.total_wall_seconds") == Approx(metric("run.wall_seconds")).epsilon(0.02));
    // The outcome's clock stops after the summaries are written, which the stored value cannot
    // include (a few per cent of this tiny run, more on a loaded machine); the last pass alone
    // would be a third of the total, so 25 % still tells the two apart.
    CHECK(metric("run.wall_seconds") == Approx(out.wall_seconds).epsilon(0.25));
    // run again: nothing to do, all 6 resumed
    const StudyOutcome again = run_study(s, o);
    CHECK(again.realizations_run == 0);
    CHECK(again.realizations_resumed == 6);
}
