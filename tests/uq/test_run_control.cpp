// run_study's progress hook (a caller's display, and its way to stop a run) and crush_one (one
// crush as a run computes it), on the 700-ball study of tests/app/studies/tiny.toml: four crushes
// of a 0.4 mm particle in about a second.
#include <catch2/catch.hpp>

#include <unistd.h>

#include <filesystem>
#include <string>
#include <vector>

#include "scratch_folder.hpp"
#include "uq/record.hpp"
#include "uq/results_store.hpp"
#include "uq/runner.hpp"
#include "uq/study.hpp"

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

    RunOptions again;
    again.output = options.output;
    const auto outcome = run_study(study, again);
    CHECK(outcome.realizations_resumed == static_cast<int>(kept.size()));
    CHECK(outcome.realizations_run == 4 - static_cast<int>(kept.size()));
    const auto all = ResultsStore::read(options.output).records;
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
