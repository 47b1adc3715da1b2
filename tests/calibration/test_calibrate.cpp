// Calibration against a stand-in whose answer is known in closed form, with the Monte Carlo
// noise of a finite sample imitated: the estimate is off by a fixed relative amount per sample
// size (common random numbers: the same seeds give the same error at every parameter), and its
// interval has the width a real sample of that size would give.
#include <catch2/catch.hpp>

#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <stdexcept>
#include <string>

#include <fmt/format.h>

#include "calibration/calibrate.hpp"
#include "calibration/monte_carlo.hpp"
#include "uq/store/results_store.hpp"
#include "uq/study/study.hpp"
#include "calibration/section.hpp"

// [calibration] is declared by calibration/, as the command declares it.
static const bool calibration_declared = (rftdem::calibration::declare_section(), true);

using namespace rftdem;

namespace {

// The stand-in's laws. sigma_c responds to the strengths (x4.4 for x3, as the DEM did) and
// falls slightly with the moduli; the exponents sum to 1, so scaling all four by s scales
// sigma_c by s exactly, as the similarity of the real model says. m = 0.75 / COV.
double true_strength(const uq::Study& s) {
    return 16.0 * std::pow(s.bond.tensile_strength_pa / 4.5e7, 0.675) *
           std::pow(s.bond.cohesion_pa / 4.5e7, 0.675) * std::pow(s.bond.modulus_pa / 7e8, -0.175) *
           std::pow(s.contact.modulus_pa / 2e9, -0.175);
}
double true_modulus(const uq::Study& s) { return 0.75 / s.field.cov; }

// Relative error of an estimate from n realizations: fixed per n, about one standard
// deviation of the least-squares m (1/sqrt(n)), high at 12 and 60 and low at 30.
double noise(int n) { return (n % 4 == 0 ? 0.6 : -0.6) / std::sqrt(static_cast<double>(n)); }

int calls = 0;
calibration::Statistics standin(const uq::Study& s, int) {
    ++calls;
    const int n = static_cast<int>(s.monte_carlo.realizations);
    calibration::Statistics st;
    st.realizations = n;
    st.characteristic_strength_mpa = true_strength(s) * (1 + 0.3 * noise(n));
    st.weibull_modulus = true_modulus(s) * (1 + noise(n));
    const double hm = uq::lsq_modulus_half_width(n), hs = 1.0 / std::sqrt(static_cast<double>(n));
    st.modulus_interval = {st.weibull_modulus * (1 - hm), st.weibull_modulus * (1 + hm)};
    st.strength_interval = {st.characteristic_strength_mpa * (1 - 0.5 * hs),
                            st.characteristic_strength_mpa * (1 + 0.5 * hs)};
    st.mle_weibull_modulus = 1.8 * st.weibull_modulus;
    return st;
}

uq::Study calibration_study(const std::string& calibration_keys) {
    return uq::parse_study(std::string(R"(
[field]
cov = 0.3
[calibration]
target_strength_mpa = 46.37
target_weibull_modulus = 2.45
)") +
                               (calibration_keys.find("stage_realizations") == std::string::npos
                                    ? "stage_realizations = [12, 30, 60]\n"
                                    : "") +
                               (calibration_keys.find("max_evaluations") == std::string::npos
                                    ? "max_evaluations = 20\n"
                                    : "") +
                               calibration_keys,
                           "calibration.toml");
}

}  // namespace

TEST_CASE("the similarity route searches the COV for m and scales moduli and strengths for sigma_c",
          "[calibration]") {
    const uq::Study study = calibration_study("");
    calls = 0;
    const auto out = calibration::calibrate(study, standin);
    REQUIRE(out.converged);
    CHECK(out.best.realizations == 60);
    CHECK(out.best.stage == 2);
    CHECK(calls == static_cast<int>(out.history.size()));
    // At N = 60 the estimate reads m (1 + noise(60)); the search zeroes the estimated misfit,
    // a secant on an exact power law hits the root to round-off, and the interval test stops it
    // once the target is inside, so the point estimate is within the 60-sample half-width.
    const double m_hat = out.best.statistics.weibull_modulus;
    CHECK(std::fabs(m_hat / 2.45 - 1) <= uq::lsq_modulus_half_width(60));
    CHECK(out.best.statistics.modulus_interval.contains(2.45));
    CHECK(out.best.statistics.strength_interval.contains(46.37));
    // Similarity: every modulus and strength moved by the same factor, the velocity by its root.
    const double s = out.best.scale;
    CHECK(out.calibrated.bond.modulus_pa == Approx(7e8 * s).epsilon(1e-12));
    CHECK(out.calibrated.contact.modulus_pa == Approx(2e9 * s).epsilon(1e-12));
    CHECK(out.calibrated.bond.tensile_strength_pa == Approx(4.5e7 * s).epsilon(1e-12));
    CHECK(out.calibrated.bond.cohesion_pa == Approx(4.5e7 * s).epsilon(1e-12));
    CHECK(out.calibrated.loading.plate_velocity_m_per_s ==
          Approx(study.loading.plate_velocity_m_per_s * std::sqrt(s)).epsilon(1e-12));
    // The stand-in's sigma_c is exactly linear in s (its exponents sum to 1), so the final
    // estimate divided by s is the unscaled one; s itself is about 46.37 / 16 (the noise of
    // the sample the scale was set from is at most 0.3 * 0.6 / sqrt(12) = 5 %).
    uq::Study unscaled = study;
    unscaled.field.cov = out.calibrated.field.cov;
    CHECK(out.best.statistics.characteristic_strength_mpa / s ==
          Approx(true_strength(unscaled) * (1 + 0.3 * noise(60))).epsilon(1e-12));
    CHECK(s == Approx(46.37 / 16.0).epsilon(0.06));
    CHECK(out.changes.find("bond.cohesion_pa") != std::string::npos);
}

TEST_CASE(
    "the Monte Carlo grows stage by stage and a stage ends once the target is inside its interval",
    "[calibration]") {
    const auto out = calibration::calibrate(calibration_study(""), standin);
    int previous_stage = 0;
    for (const auto& e : out.history) {
        CHECK(e.stage >= previous_stage);  // never back to fewer realizations
        CHECK(e.realizations == std::vector<int>{12, 30, 60}[static_cast<std::size_t>(e.stage)]);
        previous_stage = e.stage;
    }
    // At COV 0.3 the stand-in's m is 2.5 (N = 12 reads 2.5 (1 + 0.6/sqrt(12)) = 2.93, its
    // interval +/- 55 %): the target is inside at once, so stage 0 takes one evaluation.
    REQUIRE(out.history.size() >= 2);
    CHECK(out.history[0].stage == 0);
    CHECK(out.history[0].modulus_inside);
    CHECK(out.history[1].stage == 1);
    // A stage starts where the last one ended (same variables and scale), so that the real
    // simulator extends the earlier evaluation instead of repeating its crushes.
    CHECK(out.history[1].variables == out.history[0].variables);
    CHECK(out.history[1].scale == out.history[0].scale);
    // Within a stage the scale follows sigma_c: every later evaluation aims at 46.37 MPa
    // (the stand-in's noise at N = 12 is at most 0.3 * 0.6 / sqrt(12) = 5 %).
    for (std::size_t k = 1; k < out.history.size(); ++k)
        if (out.history[k].stage == out.history[k - 1].stage)
            CHECK(out.history[k].statistics.characteristic_strength_mpa ==
                  Approx(46.37).epsilon(0.25));
}

TEST_CASE("a target m outside the reachable range is reported as unreachable", "[calibration]") {
    // COV <= 0.15 gives m >= 5, whose 60-sample interval (+/- 25 %) cannot reach 2.45.
    const uq::Study study =
        calibration_study("parameters = [\"field.cov\"]\nlower = [0.05]\nupper = [0.15]\n");
    const auto out = calibration::calibrate(study, standin);
    CHECK_FALSE(out.converged);
    CHECK(out.stop_reason.find("unreachable") != std::string::npos);
    CHECK(out.calibrated.field.cov == Approx(0.15));
}

TEST_CASE("a tied strength variable moves both strengths by one factor on the strengths route",
          "[calibration]") {
    const uq::Study study = calibration_study(R"(route = "strengths"
parameters = ["bond.tensile_strength_pa+bond.cohesion_pa", "field.cov"]
lower = [1.0e7, 0.05]
upper = [5.0e8, 2.0]
max_evaluations = 200
)");
    const auto out = calibration::calibrate(study, standin);
    REQUIRE(out.converged);
    // The cohesion followed the tensile strength exactly (both start at 4.5e7 Pa).
    CHECK(out.calibrated.bond.cohesion_pa ==
          Approx(out.calibrated.bond.tensile_strength_pa).epsilon(1e-12));
    CHECK(out.calibrated.bond.tensile_strength_pa > 4.5e7);
    // The moduli and the plate velocity were kept.
    CHECK(out.calibrated.bond.modulus_pa == 7e8);
    CHECK(out.calibrated.contact.modulus_pa == 2e9);
    CHECK(out.calibrated.loading.plate_velocity_m_per_s == study.loading.plate_velocity_m_per_s);
    CHECK(out.best.scale == 1);
}

TEST_CASE("an exception inside the simulator keeps its message through NLopt", "[calibration]") {
    const uq::Study study = calibration_study(R"(route = "strengths"
parameters = ["bond.tensile_strength_pa+bond.cohesion_pa", "field.cov"]
lower = [1.0e7, 0.05]
upper = [5.0e8, 2.0]
)");
    auto failing = [](const uq::Study&, int) -> calibration::Statistics {
        throw std::runtime_error("results.h5: disk full");
    };
    CHECK_THROWS_WITH(calibration::calibrate(study, failing), "results.h5: disk full");
}

TEST_CASE("calibration inputs that cannot work are refused by the study check", "[calibration]") {
    // An integer key, a non-numeric key, a level key on the similarity route, two scatter
    // variables on it, and a tolerance finer than 60 realizations resolve (+/- 25 %).
    CHECK_THROWS_WITH(
        calibration_study("parameters = [\"loading.max_steps\"]\nlower = [1.0]\nupper = [2.0]\n"),
        Catch::Contains("integer key"));
    CHECK_THROWS_WITH(
        calibration_study("parameters = [\"field.kernel\"]\nlower = [1.0]\nupper = [2.0]\n"),
        Catch::Contains("not a numeric study key"));
    CHECK_THROWS_WITH(
        calibration_study(
            "parameters = [\"bond.cohesion_pa\"]\nlower = [1.0e7]\nupper = [1.0e9]\n"),
        Catch::Contains("similarity scaling"));
    CHECK_THROWS_WITH(
        calibration_study("parameters = [\"field.cov\", \"field.sof_m\"]\nlower = [0.05, 1e-4]\n"
                          "upper = [2.0, 1e-2]\n"),
        Catch::Contains("one scatter variable"));
    CHECK_THROWS_WITH(calibration_study("tolerance = 0.05\n"),
                      Catch::Contains("finer than 60 realizations"));
    CHECK_THROWS_WITH(calibration_study("stage_realizations = [30, 12]\n"),
                      Catch::Contains("non-decreasing"));
    CHECK_NOTHROW(calibration_study("tolerance = 0.05\nstage_realizations = [12, 1600]\n"));
}

TEST_CASE("studies that cannot be calibrated are refused", "[calibration]") {
    CHECK_THROWS_AS(calibration::validate_calibration_study(calibration_study(
                        "[[sweep]]\nkey = \"field.sof_m\"\nvalues = [1e-3, 2e-3]\n")),
                    uq::StudyError);
    uq::Study two_sizes = calibration_study("");
    two_sizes.specimen.diameters_mm = {1.0, 1.18};
    CHECK_THROWS_AS(calibration::validate_calibration_study(two_sizes), uq::StudyError);
}

TEST_CASE("the unit-cube mapping is log-scaled for positive bounds", "[calibration]") {
    CHECK(calibration::to_parameter(0.5, 1e7, 1e9) == Approx(1e8));
    CHECK(calibration::to_unit(1e8, 1e7, 1e9) == Approx(0.5));
    CHECK(calibration::to_parameter(0.25, -1.0, 1.0) == Approx(-0.5));
}

TEST_CASE("the history is written as CSV, one row per evaluation", "[calibration]") {
    const uq::Study study = calibration_study("");
    const auto out = calibration::calibrate(study, standin);
    const std::string csv = calibration::history_csv(study, out.history);
    std::size_t lines = 0;
    for (char ch : csv) lines += ch == '\n';
    CHECK(lines == out.history.size() + 1);
    CHECK(csv.rfind("evaluation,stage,realizations,field.cov,scale,sigma_c_mpa", 0) == 0);
}

TEST_CASE("the similarity route puts sigma_c on target by rescaling the final evaluation",
          "[calibration]") {
    const uq::Study study = calibration_study("");
    const auto out = calibration::calibrate(study, standin);
    REQUIRE(out.converged);
    REQUIRE(out.best.rescaled_from >= 0);
    const auto& run = out.history.at(static_cast<std::size_t>(out.best.rescaled_from));
    CHECK(run.stage == out.best.stage);
    // The stand-in's sigma_c is exactly proportional to s, so the rescaled estimate is what a
    // run at the new scale would give, and it is the target to round-off; m does not move.
    const double f = out.best.scale / run.scale;
    CHECK(f == Approx(46.37 / run.statistics.characteristic_strength_mpa).epsilon(1e-12));
    CHECK(out.best.statistics.characteristic_strength_mpa == Approx(46.37).epsilon(1e-12));
    CHECK(out.best.statistics.strength_interval.lower ==
          Approx(run.statistics.strength_interval.lower * f));
    CHECK(out.best.statistics.weibull_modulus == run.statistics.weibull_modulus);
    uq::Study at_scale = calibration::apply_variables(study, out.best.variables, out.best.scale);
    at_scale.monte_carlo.realizations = out.best.realizations;
    CHECK(standin(at_scale, 0).characteristic_strength_mpa == Approx(46.37).epsilon(1e-9));
    // The strengths route runs what it reports.
    const auto nl = calibration::calibrate(calibration_study(R"(route = "strengths"
parameters = ["bond.tensile_strength_pa+bond.cohesion_pa", "field.cov"]
lower = [1.0e7, 0.05]
upper = [5.0e8, 2.0]
max_evaluations = 200
)"),
                                           standin);
    CHECK(nl.best.rescaled_from == -1);
}

TEST_CASE("the history is written as an HDF5 table with the result as its last row",
          "[calibration]") {
    const uq::Study study = calibration_study("");
    const auto out = calibration::calibrate(study, standin);
    const auto path = std::filesystem::temp_directory_path() /
                      ("rftdem_test_history_" + std::to_string(::getpid()) + ".h5");
    auto table = calibration::history_table(study, out);
    table.rftdem_version = "test";
    uq::write_table_file(path, table);
    const auto back = uq::read_table_file(path, "history");
    std::filesystem::remove(path);
    CHECK(back.kind == "calibration");
    CHECK(back.study_text == uq::to_toml(study));
    REQUIRE(back.rows() == out.history.size() + 1);
    auto col = [&](const std::string& name) -> const uq::TableColumn& {
        for (const auto& c : back.columns)
            if (c.name == name) return c;
        FAIL("no column " << name);
        return back.columns.front();
    };
    for (std::size_t k = 0; k < out.history.size(); ++k) {
        CHECK(col("m").values[k] == out.history[k].statistics.weibull_modulus);
        CHECK(col("realizations").values[k] == out.history[k].realizations);
        CHECK(col("rescaled_from").values[k] == -1);
    }
    CHECK(col("sigma_c_mpa").values.back() == Approx(46.37).epsilon(1e-12));
    CHECK(col("sigma_c_mpa").unit == "MPa");
    CHECK(col("variable_0").description.find("field.cov") != std::string::npos);
    bool route = false;
    for (const auto& [k, v] : back.attributes) route = route || (k == "route" && v == "similarity");
    CHECK(route);
    // Columns of different lengths are refused before anything is written.
    table.columns.front().values.pop_back();
    CHECK_THROWS_AS(uq::write_table_file(path, table), std::invalid_argument);
    CHECK_FALSE(std::filesystem::exists(path));
}

namespace {

// A finished evaluation file of `text` with `n` records (their values do not matter here).
void write_evaluation(const std::filesystem::path& path, const std::string& text, int n) {
    auto store = uq::ResultsStore::open(path, text, "test");
    for (int k = 0; k < n; ++k) {
        uq::RealizationRecord r;
        r.realization = k;
        r.diameter_m = 1.2e-3;
        r.crushing_force_n = 10.0 + k;
        r.crushing_strength_mpa = r.crushing_force_n / (r.diameter_m * r.diameter_m) * 1e-6;
        store.append(r);
    }
}

}  // namespace

TEST_CASE("evaluation files keep their names when keys are added and never take another's runs",
          "[calibration]") {
    namespace fs = std::filesystem;
    const fs::path dir =
        fs::temp_directory_path() / ("rftdem-eval-names-" + std::to_string(getpid()));
    fs::remove_all(dir);
    fs::create_directories(dir);
    const auto load = [&](int n) {
        return uq::parse_study(
            "[field]\ncov = 0.4\n[monte_carlo]\nrealizations = " + std::to_string(n) + "\n",
            dir / "s.toml");
    };
    const uq::Study study8 = load(8), unsized = load(1);
    // only the keys that differ from their defaults name the point: here the changed field
    // and realization count (and the paths, which come from where the study lives), no bond key
    const std::string changed = uq::changed_keys_toml(unsized);
    CHECK(changed.find("field.cov = 0.4\n") != std::string::npos);
    CHECK(changed.find("monte_carlo.realizations = 1\n") != std::string::npos);
    CHECK(changed.find("bond.") == std::string::npos);
    const std::string stem = fmt::format("eval-{:016x}", calibration::stable_hash(changed));
    const std::string full = fmt::format("{:016x}", calibration::stable_hash(uq::to_toml(unsized)));

    int extended = 0;
    double earlier = 0;
    SECTION("a new point gets the name of its changed keys, and nothing is copied") {
        CHECK(calibration::evaluation_file(dir, study8, unsized, 8, extended, earlier, nullptr) ==
              stem + "-n8.h5");
        CHECK(extended == 0);
    }
    SECTION("a smaller evaluation under the full text's name (earlier versions) is extended") {
        write_evaluation(dir / ("eval-" + full + "-n6.h5"), uq::to_toml(load(6)), 6);
        CHECK(calibration::evaluation_file(dir, study8, unsized, 8, extended, earlier, nullptr) ==
              stem + "-n8.h5");
        CHECK(extended == 6);
        CHECK(uq::ResultsStore::read(dir / (stem + "-n8.h5")).records.size() == 6);
    }
    SECTION("a stored text without a key added since, at its default, is the same point") {
        std::string text = uq::to_toml(load(6));
        const auto at = text.find("\nrotational_inertia_scale = ");
        REQUIRE(at != std::string::npos);
        text.erase(at, text.find('\n', at + 1) - at);  // as a file from before that key
        write_evaluation(dir / (stem + "-n6.h5"), text, 6);
        CHECK(calibration::evaluation_file(dir, study8, unsized, 8, extended, earlier, nullptr) ==
              stem + "-n8.h5");
        CHECK(extended == 6);
    }
    SECTION("an interrupted evaluation of the same count under the earlier name is resumed") {
        write_evaluation(dir / ("eval-" + full + "-n8.h5"), uq::to_toml(study8), 3);
        CHECK(calibration::evaluation_file(dir, study8, unsized, 8, extended, earlier, nullptr) ==
              stem + "-n8.h5");
        CHECK(extended == 0);  // the same evaluation, not an extension of a smaller one
        CHECK(uq::ResultsStore::read(dir / (stem + "-n8.h5")).records.size() == 3);
        CHECK_FALSE(fs::exists(dir / (stem + "-n8.h5.part")));
    }
    SECTION("a file of other runs under the name (a default changed since) is left alone") {
        // the same name, but its text holds another value of a key that is now at its default
        uq::Study other = load(8);
        other.bond.tensile_strength_pa *= 2;
        const std::string other_text = uq::to_toml(other);
        write_evaluation(dir / (stem + "-n8.h5"), other_text, 8);
        CHECK(calibration::evaluation_file(dir, study8, unsized, 8, extended, earlier, nullptr) ==
              stem + "-" + full + "-n8.h5");
        CHECK(extended == 0);
        CHECK(uq::ResultsStore::read(dir / (stem + "-n8.h5")).study_text == other_text);
        // nor is a smaller file of other runs taken for this point's
        write_evaluation(dir / (stem + "-n4.h5"), uq::to_toml(other), 4);
        CHECK(calibration::evaluation_file(dir, study8, unsized, 8, extended, earlier, nullptr) ==
              stem + "-" + full + "-n8.h5");
        CHECK(extended == 0);
        // and once this point has such a second name, it keeps it when the full text's hash
        // changes (a key added since): here a second name with another hash
        write_evaluation(dir / (stem + "-0123456789abcdef-n8.h5"), uq::to_toml(study8), 8);
        CHECK(calibration::evaluation_file(dir, study8, unsized, 8, extended, earlier, nullptr) ==
              stem + "-0123456789abcdef-n8.h5");
    }
    fs::remove_all(dir);
}
