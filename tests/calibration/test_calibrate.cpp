// Calibration against a simulator whose answer is known in closed form.
#include <catch2/catch.hpp>

#include <cmath>

#include "calibration/calibrate.hpp"
#include "uq/study.hpp"

using namespace rftdem;

namespace {

// A smooth stand-in for the DEM: sigma_c grows with the bond strengths (sublinearly, as
// a brittle aggregate does), m falls as the field's COV grows. The exact solution of
// sigma_c = 46.37, m = 2.45 is tensile = 4.5e7 * (1.2)^(1/0.8) ... derived below.
calibration::Statistics model(const uq::Study& s, int) {
    const double sigma_c = 40.0 * std::pow(s.bond.tensile_strength_pa / 4.5e7, 0.8);
    const double m = 0.9 / s.field.cov;
    return {sigma_c, m};
}

uq::Study calibration_study(const std::string& extra) {
    return uq::parse_study(R"(
[field]
cov = 0.5
[bond]
tensile_strength_pa = 2.0e7
[monte_carlo]
realizations = 10
[calibration]
target_strength_mpa = 46.37
target_weibull_modulus = 2.45
parameters = ["bond.tensile_strength_pa", "field.cov"]
lower = [1.0e7, 0.05]
upper = [2.0e8, 1.0]
max_evaluations = 200
tolerance = 0.001
)" + extra,
                           "calibration.toml");
}

}  // namespace

TEST_CASE("the calibration recovers the parameters of a known model", "[calibration]") {
    const uq::Study study = calibration_study("");
    const auto out = calibration::calibrate(study, model);
    // Exact solution: 40 (t/4.5e7)^0.8 = 46.37 -> t = 4.5e7 (46.37/40)^(1/0.8);
    // 0.9 / cov = 2.45 -> cov = 0.9/2.45.
    const double t_exact = 4.5e7 * std::pow(46.37 / 40.0, 1.0 / 0.8);
    const double cov_exact = 0.9 / 2.45;
    REQUIRE(out.converged);
    // tolerance 1e-3 on the statistics: sigma_c ~ t^0.8 gives |dt/t| <= 1e-3/0.8, and
    // m ~ 1/cov gives |dcov/cov| <= 1e-3; 2e-3 leaves room for both.
    CHECK(out.calibrated.bond.tensile_strength_pa == Approx(t_exact).epsilon(2e-3));
    CHECK(out.calibrated.field.cov == Approx(cov_exact).epsilon(2e-3));
    CHECK(out.best.statistics.characteristic_strength_mpa == Approx(46.37).epsilon(1e-3));
    CHECK(out.best.statistics.weibull_modulus == Approx(2.45).epsilon(1e-3));
    CHECK(out.history.size() <= 200);
}

TEST_CASE("an unreachable target is reported as not converged", "[calibration]") {
    // m = 0.9/cov <= 0.9/0.5 = 1.8 < 2.45 when cov may not go below 0.5.
    const uq::Study study = calibration_study("");
    uq::Study bounded = study;
    bounded.calibration.lower = {1.0e7, 0.5};
    bounded.field.cov = 0.6;
    const auto out = calibration::calibrate(bounded, model);
    CHECK_FALSE(out.converged);
    // The best it can do is the bound itself.
    CHECK(out.calibrated.field.cov == Approx(0.5).epsilon(1e-2));
}

TEST_CASE("the unit-cube mapping is log-scaled for positive bounds", "[calibration]") {
    CHECK(calibration::to_parameter(0.5, 1e7, 1e9) == Approx(1e8));
    CHECK(calibration::to_unit(1e8, 1e7, 1e9) == Approx(0.5));
    CHECK(calibration::to_parameter(0.25, -1.0, 1.0) == Approx(-0.5));
}

TEST_CASE("studies that cannot be calibrated are refused", "[calibration]") {
    CHECK_THROWS_AS(calibration::validate_calibration_study(calibration_study(
                        "[[sweep]]\nkey = \"field.sof_m\"\nvalues = [1e-3, 2e-3]\n")),
                    uq::StudyError);
    uq::Study two_sizes = calibration_study("");
    two_sizes.specimen.diameters_mm = {1.0, 1.18};
    CHECK_THROWS_AS(calibration::validate_calibration_study(two_sizes), uq::StudyError);
}
