// The HDF5 results store: round trip, resume, refusal of a different study, and crash safety
// under SIGKILL.
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <catch2/catch.hpp>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "scratch_folder.hpp"
#include "uq/store/results_store.hpp"
#include "uq/study/study.hpp"

using namespace rftdem::uq;
namespace fs = std::filesystem;

namespace {

struct ScratchFolder : testing::ScratchFolder {
    ScratchFolder() : testing::ScratchFolder("rftdem_test_results") {}
};

const std::string study_text = "[study]\nname = \"test\"\nrealizations = 30\n";

// A record whose every field depends on (sweep point, realization), with curves of 0 to 160
// points, so a mix-up of rows or of curve offsets shows.
RealizationRecord make_record(int sweep_point, int realization) {
    RealizationRecord r;
    const double t = sweep_point * 1000.0 + realization;
    r.sweep_point = sweep_point;
    r.realization = realization;
    r.seed = 0x9e3779b97f4a7c15ULL * static_cast<std::uint64_t>(t + 1);
    r.diameter_m = 1.0e-3 + 1e-4 * sweep_point;
    r.crushing_force_n = 40.0 + 0.37 * t;
    r.crushing_strength_mpa = r.crushing_force_n / (r.diameter_m * r.diameter_m) * 1e-6;
    r.displacement_at_peak_m = 1e-5 * (1 + realization);
    r.bonds_total = 5000 + realization;
    r.bonds_broken_tension = 10 + realization;
    r.bonds_broken_shear = 3 + sweep_point;
    r.field = {1.0 + 1e-3 * t, 0.3, 0.2, 3.5 + t, 0.55, static_cast<std::uint64_t>(t) + 7, 2};
    r.time_step_s = 1e-9 * (1 + sweep_point);
    r.steps = 1000000LL + realization;
    r.wall_seconds = 0.25 * t;
    r.failed_by_drop = realization % 3 != 0;
    const int points = (realization % 5) * 40;
    for (int k = 0; k < points; ++k) {
        r.curve_displacement_m.push_back(1e-6 * k);
        r.curve_force_n.push_back(t + 0.5 * k);
    }
    // 0 to 6 breaks, so that the break offsets are exercised like the curve offsets.
    for (int k = 0; k < (realization + sweep_point) % 7; ++k) {
        BreakRecord b;
        b.step = 100 * k + realization;
        b.time_s = 1e-7 * (k + 1) + 1e-9 * t;
        b.plate_displacement_m = 0.2 * b.time_s;
        b.x_m = 1e-5 * k, b.y_m = -2e-5 * k + 1e-8 * t, b.z_m = 3e-5;
        b.tension = (k + realization) % 2 == 0;
        b.coefficient = 0.5 + 0.1 * k + 1e-3 * t;
        r.breaks.push_back(b);
    }
    return r;
}

bool same(const RealizationRecord& a, const RealizationRecord& b) {
    return a.sweep_point == b.sweep_point && a.realization == b.realization && a.seed == b.seed &&
           a.diameter_m == b.diameter_m && a.crushing_force_n == b.crushing_force_n &&
           a.crushing_strength_mpa == b.crushing_strength_mpa &&
           a.displacement_at_peak_m == b.displacement_at_peak_m && a.bonds_total == b.bonds_total &&
           a.bonds_broken_tension == b.bonds_broken_tension &&
           a.bonds_broken_shear == b.bonds_broken_shear && a.field.mean == b.field.mean &&
           a.field.cov == b.field.cov && a.field.min == b.field.min && a.field.max == b.field.max &&
           a.field.weak_fraction == b.field.weak_fraction &&
           a.field.weak_count == b.field.weak_count &&
           a.field.bounded_friction_bonds == b.field.bounded_friction_bonds &&
           a.time_step_s == b.time_step_s && a.steps == b.steps &&
           a.wall_seconds == b.wall_seconds && a.failed_by_drop == b.failed_by_drop &&
           a.curve_displacement_m == b.curve_displacement_m && a.curve_force_n == b.curve_force_n &&
           std::equal(a.breaks.begin(), a.breaks.end(), b.breaks.begin(), b.breaks.end(),
                      [](const BreakRecord& x, const BreakRecord& y) {
                          return x.step == y.step && x.time_s == y.time_s &&
                                 x.plate_displacement_m == y.plate_displacement_m &&
                                 x.x_m == y.x_m && x.y_m == y.y_m && x.z_m == y.z_m &&
                                 x.tension == y.tension && x.coefficient == y.coefficient;
                      });
}

std::string file_bytes(const fs::path& path) {
    std::ifstream in(path, std::ios::binary);
    return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// NaN-aware equality for the summary round trip.
bool same_number(double a, double b) { return (std::isnan(a) && std::isnan(b)) || a == b; }

SweepPointSummary make_summary(int sweep_point, bool with_size_effect) {
    SweepPointSummary s;
    s.sweep_point = sweep_point;
    s.label = "field.cov=0.3, diameter=" + std::to_string(1 + sweep_point) + "mm";
    s.diameter_m = 1e-3 * (1 + sweep_point);
    s.realizations = 30;
    s.mean_crushing_strength_mpa = 41.5;
    s.sd_crushing_strength_mpa = 17.25;
    s.lsq = {2.4, 46.3, 0.97, 30};
    s.mle = {2.6, 46.1};
    s.mle.sample_size = 30;
    s.intervals.confidence = 0.95;
    s.intervals.resamples = 1000;
    s.intervals.resamples_used = 1000;
    s.intervals.lsq_weibull_modulus = {1.9, 3.1};
    s.intervals.lsq_characteristic_strength = {40.0, 52.0};
    s.intervals.mle_weibull_modulus = {2.0, 3.3};
    s.intervals.mle_characteristic_strength = {41.0, 51.0};
    if (with_size_effect) {
        SizeEffectFit f;
        f.sizes = 2;
        f.degrees_of_freedom = 0;
        f.slope = -0.38;
        f.intercept = 1.2;
        f.slope_standard_error = std::nan("");
        f.confidence = 0.95;
        f.r_squared = 1.0;
        s.size_effect = f;  // slope_interval stays NaN, as for 2 sizes
    }
    s.coordinates = {{"field.cov", 0.3}, {"diameter", s.diameter_m}};
    if (sweep_point == 0) s.metrics = {{"kl.variance_error", 0.012}};
    return s;
}

}  // namespace

TEST_CASE("records survive a round trip through the file", "[results_store]") {
    ScratchFolder scratch;
    const fs::path path = scratch.path / "nested" / "results.h5";
    // the results file's folder must exist: rftdem creates no folder it was not asked for
    CHECK_THROWS_AS(ResultsStore::open(path, study_text, "0.1.0-test"), rftdem::uq::InputError);
    CHECK_FALSE(fs::exists(path.parent_path()));
    fs::create_directories(path.parent_path());
    std::vector<RealizationRecord> appended;
    {
        ResultsStore store = ResultsStore::open(path, study_text, "0.1.0-test");
        // Out of order, as threads finish: the store keeps rows sorted.
        for (auto [sp, r] : {std::pair{1, 2}, {0, 0}, {1, 0}, {0, 4}, {0, 1}, {2, 3}}) {
            appended.push_back(make_record(sp, r));
            store.append(appended.back());
        }
        CHECK(store.size() == 6);
        CHECK(store.study_text() == study_text);
        CHECK(store.rftdem_version() == "0.1.0-test");
    }
    std::sort(appended.begin(), appended.end(), [](const auto& a, const auto& b) {
        return std::pair{a.sweep_point, a.realization} < std::pair{b.sweep_point, b.realization};
    });
    const ResultsFile file = ResultsStore::read(path);
    CHECK(file.study_text == study_text);
    CHECK(file.rftdem_version == "0.1.0-test");
    CHECK(file.rftdem_versions == std::vector<std::string>{"0.1.0-test"});
    REQUIRE(file.records.size() == appended.size());
    for (std::size_t k = 0; k < appended.size(); ++k) {
        INFO("row " << k);
        CHECK(same(file.records[k], appended[k]));  // exact: doubles stored as IEEE binary64
    }
    CHECK(file.summaries.empty());
}

TEST_CASE("summaries survive a round trip and an append discards them", "[results_store]") {
    ScratchFolder scratch;
    const fs::path path = scratch.path / "results.h5";
    ResultsStore store = ResultsStore::open(path, study_text, "v");
    store.append(make_record(0, 0));
    const std::vector<SweepPointSummary> written{make_summary(0, true), make_summary(1, false)};
    store.write_summaries(written, {{"run_seconds", 12.5}});
    const ResultsFile file = ResultsStore::read(path);
    REQUIRE(file.summaries.size() == 2);
    for (std::size_t k = 0; k < 2; ++k) {
        const SweepPointSummary& a = file.summaries[k];
        const SweepPointSummary& b = written[k];
        CHECK(a.sweep_point == b.sweep_point);
        CHECK(a.label == b.label);
        CHECK(a.diameter_m == b.diameter_m);
        CHECK(a.realizations == b.realizations);
        CHECK(a.sd_crushing_strength_mpa == b.sd_crushing_strength_mpa);
        CHECK(a.lsq.weibull_modulus == b.lsq.weibull_modulus);
        CHECK(a.lsq.r_squared == b.lsq.r_squared);
        CHECK(a.mle.characteristic_strength == b.mle.characteristic_strength);
        CHECK(a.intervals.resamples_used == b.intervals.resamples_used);
        CHECK(a.intervals.mle_weibull_modulus.upper == b.intervals.mle_weibull_modulus.upper);
        CHECK(a.intervals.lsq_characteristic_strength.lower ==
              b.intervals.lsq_characteristic_strength.lower);
        CHECK(a.size_effect.has_value() == b.size_effect.has_value());
        CHECK(a.coordinates.size() == 2);
        CHECK(a.metrics.size() == b.metrics.size());
    }
    const SizeEffectFit& size_effect = *file.summaries[0].size_effect;
    CHECK(size_effect.sizes == 2);
    CHECK(size_effect.slope == -0.38);
    CHECK(same_number(size_effect.slope_interval.lower, std::nan("")));
    CHECK(same_number(size_effect.slope_standard_error, std::nan("")));
    // Coordinates come back sorted by name.
    CHECK(file.summaries[1].coordinates[0].name == "diameter");
    CHECK(file.summaries[1].coordinates[1].name == "field.cov");
    CHECK(file.summaries[1].coordinates[1].value == 0.3);
    CHECK(file.summaries[0].metrics[0].name == "kl.variance_error");
    REQUIRE(file.study_metrics.size() == 1);
    CHECK(file.study_metrics[0].name == "run_seconds");
    CHECK(file.study_metrics[0].value == 12.5);

    store.append(make_record(0, 1));
    CHECK(store.summaries().empty());
    CHECK(ResultsStore::read(path).summaries.empty());
}

TEST_CASE("re-opening resumes with the finished realizations", "[results_store]") {
    ScratchFolder scratch;
    const fs::path path = scratch.path / "results.h5";
    // A long study text (80 kB, more than any HDF5 buffer) must compare equal after reading.
    std::string long_study_text;
    for (int line = 0; line < 4000; ++line) {
        long_study_text += "key_" + std::to_string(line) + " = 0.25 # comment\n";
    }
    const std::string study_text = long_study_text;
    {
        ResultsStore store = ResultsStore::open(path, study_text, "v1");
        for (int r = 0; r < 3; ++r) store.append(make_record(0, r));
    }
    ResultsStore store = ResultsStore::open(path, study_text, "v2");
    CHECK(store.size() == 3);
    for (int r = 0; r < 3; ++r) CHECK(store.has(0, r));
    CHECK_FALSE(store.has(0, 3));
    CHECK_FALSE(store.has(1, 0));
    CHECK(same(store.records()[2], make_record(0, 2)));
    CHECK(store.rftdem_version() == "v1");
    CHECK_THROWS_AS(store.append(make_record(0, 1)), std::invalid_argument);  // no repeats
    store.append(make_record(0, 3));
    CHECK(ResultsStore::read(path).records.size() == 4);
    CHECK(ResultsStore::read(path).rftdem_versions == std::vector<std::string>{"v1", "v2"});
}

TEST_CASE("a different study is refused and the file left untouched", "[results_store]") {
    ScratchFolder scratch;
    const fs::path path = scratch.path / "results.h5";
    {
        ResultsStore store = ResultsStore::open(path, study_text, "v");
        store.append(make_record(0, 0));
    }
    const std::string before = file_bytes(path);
    const auto mtime_before = fs::last_write_time(path);
    CHECK_THROWS_WITH(
        ResultsStore::open(path, study_text + "realizations = 31\n", "v"),
        Catch::Contains("holds results of a different study") && Catch::Contains(path.string()));
    // the refusal names the keys that differ, with both values
    CHECK_THROWS_WITH(
        ResultsStore::open(path, "[study]\nname = \"test\"\nrealizations = 12\n", "v"),
        Catch::Contains("study.realizations: 30 in the file, 12 here"));
    CHECK(file_bytes(path) == before);
    CHECK(fs::last_write_time(path) == mtime_before);
    // The refusal released the lock: the right study still opens.
    CHECK(ResultsStore::open(path, study_text, "v").size() == 1);
}

TEST_CASE("a text the caller judges the same study resumes the file under the new text",
          "[results_store]") {
    ScratchFolder scratch;
    const fs::path path = scratch.path / "results.h5";
    {
        ResultsStore store = ResultsStore::open(path, study_text, "v");
        store.append(make_record(0, 0));
        store.write_summaries({make_summary(0, false)});
    }
    const std::string longer = study_text + "realizations = 31\n";
    std::string asked;
    {
        ResultsStore store = ResultsStore::open(path, longer, "v", [&](const std::string& stored) {
            asked = stored;
            return true;
        });
        CHECK(asked == study_text);  // the predicate saw the stored text
        CHECK(store.study_text() == longer);
        CHECK(store.size() == 1);          // the records are kept
        CHECK(store.summaries().empty());  // they summarised the old text's runs
    }
    CHECK(ResultsStore::read(path).study_text == longer);  // durable
    // A predicate that says no is the plain refusal.
    CHECK_THROWS_WITH(
        ResultsStore::open(path, study_text, "v", [](const std::string&) { return false; }),
        Catch::Contains("holds results of a different study"));
}

TEST_CASE("a file that is not a results file is refused and left untouched", "[results_store]") {
    ScratchFolder scratch;
    const fs::path path = scratch.path / "results.h5";
    { std::ofstream(path) << "not HDF5 at all\n"; }
    CHECK_THROWS_WITH(ResultsStore::open(path, study_text, "v"),
                      Catch::Contains("is not a readable rftdem results file"));
    CHECK(file_bytes(path) == "not HDF5 at all\n");
}

TEST_CASE("bad appends are refused without touching the file", "[results_store]") {
    ScratchFolder scratch;
    const fs::path path = scratch.path / "results.h5";
    ResultsStore store = ResultsStore::open(path, study_text, "v");
    store.append(make_record(0, 0));
    const std::string before = file_bytes(path);
    RealizationRecord ragged = make_record(0, 1);
    ragged.curve_force_n.push_back(1.0);
    CHECK_THROWS_AS(store.append(ragged), std::invalid_argument);
    CHECK_THROWS_WITH(store.append(make_record(0, 0)), Catch::Contains("already stored"));
    CHECK(store.size() == 1);
    CHECK(file_bytes(path) == before);
}

TEST_CASE("a batch is stored whole, in one commit, or not at all", "[results_store]") {
    ScratchFolder scratch;
    const fs::path path = scratch.path / "results.h5";
    ResultsStore store = ResultsStore::open(path, study_text, "v");
    store.append(make_record(0, 0));
    const std::string before = file_bytes(path);
    // A repeat inside the batch, a record already stored, a ragged curve: each refuses the
    // whole batch, the file and the store unchanged (its good records are not half-stored).
    CHECK_THROWS_WITH(store.append(std::vector{make_record(1, 0), make_record(1, 0)}),
                      Catch::Contains("already stored"));
    CHECK_THROWS_WITH(store.append(std::vector{make_record(1, 0), make_record(0, 0)}),
                      Catch::Contains("already stored"));
    RealizationRecord ragged = make_record(1, 1);
    ragged.curve_force_n.push_back(1.0);
    CHECK_THROWS_AS(store.append(std::vector{make_record(1, 0), ragged}), std::invalid_argument);
    CHECK(store.size() == 1);
    CHECK_FALSE(store.has(1, 0));
    CHECK(file_bytes(path) == before);
    // A good batch: every record, in key order in memory, bit for bit after a reread.
    const std::vector batch{make_record(2, 1), make_record(1, 0), make_record(2, 0)};
    store.append(batch);
    CHECK(store.size() == 4);
    const auto records = ResultsStore::read(path).records;
    REQUIRE(records.size() == 4);
    CHECK(same(records[1], make_record(1, 0)));
    CHECK(same(records[2], make_record(2, 0)));
    CHECK(same(records[3], make_record(2, 1)));
}

TEST_CASE("a second writer of the same file is refused", "[results_store]") {
    ScratchFolder scratch;
    const fs::path path = scratch.path / "results.h5";
    {
        ResultsStore first = ResultsStore::open(path, study_text, "v");
        CHECK_THROWS_WITH(ResultsStore::open(path, study_text, "v"),
                          Catch::Contains("another rftdem process"));
        // the refused writer leaves the holder's lock file alone
        CHECK(fs::exists(path.string() + ".lock"));
    }
    // a writer that finished leaves no lock file beside its output
    CHECK_FALSE(fs::exists(path.string() + ".lock"));
    CHECK_NOTHROW(ResultsStore::open(path, study_text, "v"));
    // one left by a killed writer (no process holds it) is taken over and removed at the end
    { std::ofstream(path.string() + ".lock"); }
    CHECK_NOTHROW(ResultsStore::open(path, study_text, "v"));
    CHECK_FALSE(fs::exists(path.string() + ".lock"));
}

TEST_CASE("a stale temporary file does not break opening", "[results_store]") {
    ScratchFolder scratch;
    const fs::path path = scratch.path / "results.h5";
    {
        ResultsStore store = ResultsStore::open(path, study_text, "v");
        store.append(make_record(0, 0));
        store.append(make_record(0, 1));
    }
    // What a kill during the write leaves: a truncated copy of a real file as <path>.tmp.
    const std::string bytes = file_bytes(path);
    {
        std::ofstream(path.string() + ".tmp", std::ios::binary)
            << bytes.substr(0, bytes.size() / 2);
    }
    ResultsStore store = ResultsStore::open(path, study_text, "v");
    CHECK(store.size() == 2);
    CHECK_FALSE(fs::exists(path.string() + ".tmp"));
    store.append(make_record(0, 2));
    CHECK(ResultsStore::read(path).records.size() == 3);
}

TEST_CASE("appends from several threads all arrive", "[results_store]") {
    ScratchFolder scratch;
    const fs::path path = scratch.path / "results.h5";
    ResultsStore store = ResultsStore::open(path, study_text, "v");
    std::vector<std::thread> threads;
    for (int t = 0; t < 3; ++t) {
        threads.emplace_back([&store, t] {
            for (int r = 0; r < 8; ++r) store.append(make_record(t, r));
        });
    }
    for (auto& thread : threads) thread.join();
    const ResultsFile file = ResultsStore::read(path);
    REQUIRE(file.records.size() == 24);
    for (int k = 0; k < 24; ++k) CHECK(same(file.records[k], make_record(k / 8, k % 8)));
}

TEST_CASE("SIGKILL at any moment leaves a readable prefix and resumes", "[results_store]") {
    // A child process appends realizations 0, 1, 2, ... of sweep point 0, resuming from what
    // the file holds; the parent reads the file while the child writes, then SIGKILLs it after
    // 40-190 ms (varied by a fixed generator: different phases of the write cycle). After
    // every kill the file must open and hold exactly realizations 0..k-1, each equal to what
    // was appended, with k never decreasing: none lost, none repeated, no corruption.
    ScratchFolder scratch;
    const fs::path path = scratch.path / "results.h5";
    SplitMix64 delays(2024);
    std::size_t previous = 0;
    auto check_prefix = [](const ResultsFile& file) {
        for (std::size_t k = 0; k < file.records.size(); ++k) {
            if (!same(file.records[k], make_record(0, static_cast<int>(k)))) return false;
        }
        return true;
    };
    const int rounds = 6;
    for (int round = 0; round < rounds; ++round) {
        const pid_t child = ::fork();
        REQUIRE(child >= 0);
        if (child == 0) {
            try {
                ResultsStore store = ResultsStore::open(path, study_text, "v");
                for (int r = 0; r < 1000000; ++r) {
                    if (!store.has(0, r)) store.append(make_record(0, r));
                }
            } catch (...) {
                ::_exit(3);
            }
            ::_exit(0);
        }
        const auto deadline =
            std::chrono::steady_clock::now() + std::chrono::milliseconds(40 + delays.below(150));
        // The last round first waits (up to 20 s) for the child to store a record of its own,
        // so a heavily loaded machine cannot leave the file empty throughout.
        const bool wait_for_growth = round == rounds - 1;
        const auto patience = std::chrono::steady_clock::now() + std::chrono::seconds(20);
        int reads = 0, good_reads = 0;
        bool grown = false;  // a read saw more records than the last round ended with
        // (The wait is a condition of the loop, not a deadline pushed forward by a millisecond:
        // a loaded machine can deschedule this thread for longer than that.)
        while (std::chrono::steady_clock::now() < deadline ||
               (wait_for_growth && !grown && std::chrono::steady_clock::now() < patience)) {
            if (fs::exists(path)) {
                ++reads;
                try {
                    const ResultsFile file = ResultsStore::read(path);
                    good_reads += check_prefix(file);
                    grown = grown || file.records.size() > previous;
                } catch (const std::exception&) {
                }
            }
        }
        ::kill(child, SIGKILL);
        int status = 0;
        ::waitpid(child, &status, 0);
        INFO("round " << round);
        REQUIRE(WIFSIGNALED(status));  // the child was still writing, not dead of an error
        CHECK(WTERMSIG(status) == SIGKILL);
        CHECK(good_reads == reads);       // readable throughout, by a concurrent reader
        if (!fs::exists(path)) continue;  // killed before it created the file
        const ResultsFile file = ResultsStore::read(path);
        CHECK(check_prefix(file));
        CHECK(file.records.size() >= previous);
        previous = file.records.size();
    }
    CHECK(previous > 0);
    ResultsStore store = ResultsStore::open(path, study_text, "v");  // the lock died with it
    CHECK(store.size() == previous);
    CHECK(store.has(0, static_cast<int>(previous) - 1));
    CHECK_FALSE(store.has(0, static_cast<int>(previous)));
}

// Not a test: writes a synthetic study (COV x SOF x 4 sizes, 30 Weibull realizations each,
// summaries from the real estimators) for checking python/scripts/plot_results.py by eye. Hidden
// ("[.]"), so CTest does not run it:
//   RFTDEM_SYNTHETIC_RESULTS=/tmp/synthetic.h5 test_uq "[.synthetic]"
TEST_CASE("write a synthetic results file", "[.synthetic]") {
    const char* target = std::getenv("RFTDEM_SYNTHETIC_RESULTS");
    const fs::path path = target ? target : "synthetic_results.h5";
    fs::remove(path);
    ResultsStore store = ResultsStore::open(path, "[synthetic]\n", "synthetic");
    const std::vector<double> covs{0.03, 0.3, 1.0}, sofs_m{1e-4, 1e-3};
    const std::vector<double> diameters_mm{1.0, 1.2, 1.5, 1.8};
    const int realizations = 30;
    std::vector<SweepPointSummary> summaries;
    SplitMix64 generator(99);
    int sweep_point = 0;
    for (double cov : covs) {
        for (double sof_m : sofs_m) {
            std::vector<double> size_d, size_sc;
            for (double d_mm : diameters_mm) {
                // Invented trends: m falls with COV, sigma_c falls with COV and size
                // (b = -3/m) and rises slightly with SOF.
                const double m = 6.0 - 3.0 * cov;
                const double sigma_c =
                    46.37 * std::pow(d_mm / 1.18, -3.0 / m) * (1 - 0.2 * cov) * (1 + 20 * sof_m);
                std::vector<double> strengths;
                for (int r = 0; r < realizations; ++r) {
                    RealizationRecord rec;
                    rec.sweep_point = sweep_point;
                    rec.realization = r;
                    rec.seed = generator.next();
                    rec.diameter_m = d_mm * 1e-3;
                    rec.crushing_strength_mpa =
                        weibull_quantile(generator.uniform_open(), m, sigma_c);
                    rec.crushing_force_n =
                        rec.crushing_strength_mpa * 1e6 * rec.diameter_m * rec.diameter_m;
                    rec.displacement_at_peak_m =
                        0.02 * rec.diameter_m * std::sqrt(rec.crushing_strength_mpa / 46.37);
                    rec.bonds_total = static_cast<int>(6000 * d_mm * d_mm * d_mm);
                    rec.bonds_broken_tension = 40 + static_cast<int>(generator.below(40));
                    rec.bonds_broken_shear = 10 + static_cast<int>(generator.below(20));
                    const double spread = cov * (0.8 + 0.4 * generator.uniform_open());
                    rec.field = {1.0 + 0.05 * (generator.uniform_open() - 0.5),
                                 spread,
                                 std::exp(-3 * spread),
                                 std::exp(3 * spread),
                                 0.5 + 0.1 * (generator.uniform_open() - 0.5),
                                 0,
                                 0};
                    rec.field.weak_count =
                        static_cast<std::uint64_t>(rec.field.weak_fraction * 2000 * d_mm);
                    rec.time_step_s = 2e-9;
                    rec.steps = 400000;
                    rec.wall_seconds = 20 * d_mm;
                    rec.failed_by_drop = true;
                    const int points = 60;
                    for (int k = 0; k < points; ++k) {
                        const double u = 1.3 * k / (points - 1);  // in units of peak displacement
                        const double shape =
                            u <= 1 ? u * u * (1.5 - 0.5 * u) * 2 / 2 : 0.3 + 0.1 * std::cos(20 * u);
                        rec.curve_displacement_m.push_back(u * rec.displacement_at_peak_m);
                        rec.curve_force_n.push_back(rec.crushing_force_n * shape);
                    }
                    strengths.push_back(rec.crushing_strength_mpa);
                    store.append(rec);
                }
                SweepPointSummary s;
                s.sweep_point = sweep_point;
                s.label = "field.cov=" + std::to_string(cov).substr(0, 4) +
                          ", field.sof_m=" + std::to_string(sof_m).substr(0, 6) +
                          ", diameter=" + std::to_string(d_mm).substr(0, 3) + "mm";
                s.diameter_m = d_mm * 1e-3;
                s.realizations = realizations;
                s.lsq = fit_weibull_least_squares(strengths);
                s.mle = fit_weibull_maximum_likelihood(strengths);
                s.intervals = bootstrap_weibull(strengths, 500, 0.95, 7 + sweep_point);
                double mean = 0, var = 0;
                for (double v : strengths) mean += v / realizations;
                for (double v : strengths) var += (v - mean) * (v - mean) / (realizations - 1);
                s.mean_crushing_strength_mpa = mean;
                s.sd_crushing_strength_mpa = std::sqrt(var);
                s.coordinates = {{"field.cov", cov}, {"field.sof_m", sof_m}, {"diameter_mm", d_mm}};
                s.metrics = {{"dem.mean_wall_seconds", 20 * d_mm}};
                summaries.push_back(s);
                size_d.push_back(d_mm);
                size_sc.push_back(s.lsq.characteristic_strength);
                ++sweep_point;
            }
            const SizeEffectFit fit = fit_size_effect(size_d, size_sc, 0.95);
            for (std::size_t k = summaries.size() - diameters_mm.size(); k < summaries.size();
                 ++k) {
                summaries[k].size_effect = fit;
            }
        }
    }
    store.write_summaries(summaries, {{"run_seconds", 1234.5}});
    CHECK(ResultsStore::read(path).summaries.size() == summaries.size());
}

TEST_CASE("a target that is not a results file is refused before anything is created beside it",
          "[store][errors]") {
    ScratchFolder dir;
    // A folder, a device and a study file: each refused as input (InputError: exit code 2),
    // and no "<target>.lock" left behind.
    const fs::path study = dir.path / "study.toml";
    std::ofstream(study) << "[study]\nseed = 1\n";
    for (const fs::path& target : {dir.path, fs::path("/dev/null"), study}) {
        CHECK_THROWS_AS(ResultsStore::open(target, study_text, "test"), InputError);
        CHECK_FALSE(fs::exists(target.string() + ".lock"));
    }
    CHECK(fs::exists("/dev/null"));
    CHECK(fs::is_character_file("/dev/null"));  // not replaced by a rename
    // A results file of another study: refused, the file unchanged, no lock left.
    const fs::path results = dir.path / "other.h5";
    { auto store = ResultsStore::open(results, study_text, "test"); }
    fs::remove(results.string() + ".lock");
    const auto before = fs::file_size(results);
    CHECK_THROWS_WITH(ResultsStore::open(results, study_text + "# changed\n", "test"),
                      Catch::Contains("different study"));
    CHECK(fs::file_size(results) == before);
    CHECK_FALSE(fs::exists(results.string() + ".lock"));
}
