// Size-effect fit ln sigma_c = a + b ln d (docs/model.md 5) and the Student t quantiles behind its
// confidence interval.
#include <array>
#include <catch2/catch.hpp>
#include <cmath>
#include <stdexcept>

#include "uq/stats/size_effect.hpp"

using namespace rftdem::uq;
using Catch::Matchers::WithinAbs;
using Catch::Matchers::WithinRel;

TEST_CASE("an exact power law is recovered", "[size_effect]") {
    // sigma_c = 46.37 MPa (d / 1.18 mm)^-1.2 at the four sizes of docs/model.md 7.2: the residuals
    // are rounding only (~1e-16 in ln), so b to 1e-12 and a zero-width interval.
    const std::array<double, 4> d_m{1.0e-3, 1.2e-3, 1.5e-3, 1.8e-3};
    std::array<double, 4> sigma_c_mpa{};
    for (std::size_t k = 0; k < d_m.size(); ++k) {
        sigma_c_mpa[k] = 46.37 * std::pow(d_m[k] / 1.18e-3, -1.2);
    }
    const SizeEffectFit fit = fit_size_effect(d_m, sigma_c_mpa, 0.95);
    CHECK(fit.sizes == 4);
    CHECK(fit.degrees_of_freedom == 2);
    CHECK_THAT(fit.slope, WithinAbs(-1.2, 1e-12));
    // a = ln 46.37 + 1.2 ln 1.18e-3
    CHECK_THAT(fit.intercept, WithinAbs(std::log(46.37) + 1.2 * std::log(1.18e-3), 1e-10));
    CHECK_THAT(fit.r_squared, WithinAbs(1.0, 1e-12));
    CHECK(fit.slope_interval.width() < 1e-10);
    CHECK(fit.slope_interval.contains(fit.slope));
}

TEST_CASE("a 3-point fit computed by hand", "[size_effect]") {
    // d = 1, e, e^2 and sigma_c = e, e^2, e^4: x = 0, 1, 2 and y = 1, 2, 4.
    // x_mean = 1, y_mean = 7/3, Sxx = 2, Sxy = (-1)(-4/3) + 0 + (1)(5/3) = 3,
    // Syy = 16/9 + 1/9 + 25/9 = 14/3.
    // b = 3/2, a = 7/3 - 3/2 = 5/6, R^2 = 9 / (2 * 14/3) = 27/28 = 0.9642857,
    // SSE = Syy - b Sxy = 14/3 - 9/2 = 1/6, SE(b) = sqrt(SSE / (n - 2) / Sxx) = sqrt(1/12)
    // = 0.2886751; t(0.975, 1 dof) = tan(0.475 pi) = 12.706205, so the 95 % interval is
    // 1.5 -+ 3.667966 = [-2.167966, 5.167966].
    const std::array<double, 3> d{1.0, std::exp(1.0), std::exp(2.0)};
    const std::array<double, 3> sigma_c{std::exp(1.0), std::exp(2.0), std::exp(4.0)};
    const SizeEffectFit fit = fit_size_effect(d, sigma_c, 0.95);
    CHECK(fit.degrees_of_freedom == 1);
    CHECK_THAT(fit.slope, WithinRel(1.5, 1e-12));
    CHECK_THAT(fit.intercept, WithinRel(5.0 / 6.0, 1e-12));
    CHECK_THAT(fit.r_squared, WithinRel(27.0 / 28.0, 1e-12));
    CHECK_THAT(fit.slope_standard_error, WithinRel(std::sqrt(1.0 / 12.0), 1e-12));
    // 1e-6 relative: the hand values carry 7 significant digits (the t quantile itself is
    // bisected to ~1e-12).
    CHECK_THAT(fit.slope_interval.lower, WithinRel(-2.167966, 1e-6));
    CHECK_THAT(fit.slope_interval.upper, WithinRel(5.167966, 1e-6));
}

TEST_CASE("two sizes give the exact slope and no interval", "[size_effect]") {
    // b = ln(40/50) / ln(1.8/1.0) = -0.223144 / 0.587787 = -0.379634; nothing is left to
    // estimate an error from, so the interval is NaN and dof = 0.
    const std::array<double, 2> d{1.0e-3, 1.8e-3};
    const std::array<double, 2> sigma_c{50.0, 40.0};
    const SizeEffectFit fit = fit_size_effect(d, sigma_c);
    CHECK(fit.degrees_of_freedom == 0);
    CHECK_THAT(fit.slope, WithinRel(-0.379634, 1e-5));
    CHECK(fit.r_squared == 1.0);
    CHECK(std::isnan(fit.slope_standard_error));
    CHECK(std::isnan(fit.slope_interval.lower));
    CHECK(std::isnan(fit.slope_interval.upper));
}

TEST_CASE("bad size-effect input is refused", "[size_effect]") {
    const std::array<double, 1> one{1.0};
    const std::array<double, 2> two{1.0, 2.0};
    const std::array<double, 2> same{1.0, 1.0};
    const std::array<double, 2> negative{1.0, -2.0};
    const std::array<double, 3> three{1.0, 2.0, 3.0};
    CHECK_THROWS_AS(fit_size_effect(one, one), std::invalid_argument);
    CHECK_THROWS_AS(fit_size_effect(two, three), std::invalid_argument);
    CHECK_THROWS_WITH(fit_size_effect(same, two), Catch::Contains("diameters are equal"));
    CHECK_THROWS_AS(fit_size_effect(two, negative), std::invalid_argument);
    CHECK_THROWS_AS(fit_size_effect(two, two, 1.5), std::invalid_argument);
}

TEST_CASE("Student t quantiles match closed forms and tables", "[size_effect]") {
    // Closed forms: 1 dof (Cauchy) t = tan(pi (p - 1/2)); 2 dof t = (2p - 1) / sqrt(2 p (1 - p)).
    // Bisection to ~1e-12 relative, so 1e-9.
    for (double p : {0.6, 0.9, 0.975, 0.995}) {
        CHECK_THAT(student_t_quantile(p, 1), WithinRel(std::tan(M_PI * (p - 0.5)), 1e-9));
        CHECK_THAT(student_t_quantile(p, 2),
                   WithinRel((2 * p - 1) / std::sqrt(2 * p * (1 - p)), 1e-9));
    }
    // Tables (6 significant digits): t(0.975, 3) = 3.18245, t(0.975, 10) = 2.22814,
    // t(0.95, 30) = 1.69726; a large dof tends to the normal quantile 1.959964.
    CHECK_THAT(student_t_quantile(0.975, 3), WithinRel(3.18245, 2e-6));
    CHECK_THAT(student_t_quantile(0.975, 10), WithinRel(2.22814, 2e-6));
    CHECK_THAT(student_t_quantile(0.95, 30), WithinRel(1.69726, 2e-6));
    CHECK_THAT(student_t_quantile(0.975, 1000000), WithinRel(1.959964, 1e-5));
    CHECK_THAT(student_t_quantile(0.025, 10), WithinRel(-2.22814, 2e-6));
    CHECK_THAT(student_t_cdf(0.0, 7), WithinAbs(0.5, 1e-15));
}
