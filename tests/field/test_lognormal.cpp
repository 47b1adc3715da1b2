#include "field/lognormal.hpp"
#include "field/random.hpp"

#include <catch2/catch.hpp>

#include <cmath>
#include <numbers>
#include <vector>

using namespace rftdem::field;

namespace {
std::vector<double> normals(std::size_t n, std::uint64_t seed) {
    std::vector<double> z(n);
    RandomStream(seed, 0).fill_normal(z);
    return z;
}
}  // namespace

TEST_CASE("docs/model.md 4 parameters: sigma_ln and mu_ln", "[field][lognormal]") {
    LognormalParams p{2.0, 0.3};
    CHECK(p.sigma_ln() == Approx(std::sqrt(std::log(1.09))).epsilon(1e-14));
    CHECK(p.mu_ln() == Approx(std::log(2.0) - 0.5 * std::log(1.09)).epsilon(1e-14));
    CHECK_THROWS_AS(LognormalParams({1.0, -0.1}).sigma_ln(), std::invalid_argument);
    CHECK_THROWS_AS(LognormalParams({0.0, 0.1}).mu_ln(), std::invalid_argument);
}

TEST_CASE("coefficient has mean 1 and the target COV", "[field][lognormal]") {
    const std::size_t n = 200'000;
    const auto z = normals(n, 3);
    std::vector<double> c(n);
    for (double cov : {0.1, 0.3, 0.5}) {
        to_coefficient(cov, z, c);
        const FieldStatistics s = field_statistics(c);
        // sd of the sample mean = cov / sqrt(n) (<= 1.1e-3); 5 sd.
        CHECK(std::abs(s.mean - 1) < 5 * cov / std::sqrt(double(n)));
        // sd of the sample COV ~ cov * sqrt((kurtosis - 1) / 4n) < 0.01 cov for these COVs; 5 sd.
        CHECK(std::abs(s.cov - cov) < 0.05 * cov);
    }
}

TEST_CASE("COV = 1 gives the right median and upper tail", "[field][lognormal]") {
    const std::size_t n = 200'000;
    const auto z = normals(n, 5);
    std::vector<double> c(n);
    to_coefficient(1.0, z, c);
    const double sigma = std::sqrt(std::log(2.0));
    const double median = std::exp(-0.5 * sigma * sigma);
    const double q977 = std::exp(-0.5 * sigma * sigma + 2 * sigma);  // P(c > q977) = 1 - Phi(2)
    double below_median = 0, above = 0;
    for (double v : c) below_median += v <= median, above += v > q977;
    below_median /= double(n), above /= double(n);
    // Binomial sd = sqrt(p (1-p) / n): 1.1e-3 and 3.3e-4; 5 sd.
    CHECK(std::abs(below_median - 0.5) < 5 * 1.12e-3);
    CHECK(std::abs(above - 0.0227501) < 5 * 3.34e-4);
    const FieldStatistics s = field_statistics(c);
    CHECK(std::abs(s.mean - 1) < 5 * 1.0 / std::sqrt(double(n)));  // sd = cov / sqrt(n)
    // var(c^2) = E c^4 - (E c^2)^2 = 64 - 4 = 60 -> sd of the sample variance ~ sqrt(60/n) = 0.017;
    // 5 sd on COV ~ var/2.
    CHECK(std::abs(s.cov - 1) < 0.05);
    CHECK(s.weak_fraction == Approx(double(s.weak_count) / double(n)));
}

TEST_CASE("COV = 0 skips the field: every coefficient is exactly 1", "[field][lognormal]") {
    const auto z = normals(100, 1);
    std::vector<double> c(100, -1);
    to_coefficient(0.0, z, c);
    for (double v : c) REQUIRE(v == 1.0);
    const FieldStatistics s = field_statistics(c);
    CHECK(s.cov == 0.0);
    CHECK(s.weak_count == 100);  // coefficient <= 1 counts as weak
}

TEST_CASE("bond coefficients by arithmetic, harmonic and minimum averaging", "[field][lognormal]") {
    const std::vector<double> ball{1.0, 3.0, 0.5};
    const std::vector<int> a{0, 1}, b{1, 2};
    std::vector<double> out(2);
    bond_coefficients(ball, a, b, parse_bond_averaging("arithmetic"), out);
    CHECK(out == std::vector<double>{2.0, 1.75});
    bond_coefficients(ball, a, b, parse_bond_averaging("harmonic"), out);
    CHECK(out[0] == Approx(1.5).epsilon(1e-15));
    CHECK(out[1] == Approx(2 * 1.5 / 3.5).epsilon(1e-15));
    bond_coefficients(ball, a, b, parse_bond_averaging("minimum"), out);
    CHECK(out == std::vector<double>{1.0, 0.5});
    CHECK_THROWS_AS(parse_bond_averaging("geometric"), std::invalid_argument);
    const std::vector<int> bad{3};
    std::vector<double> one(1);
    CHECK_THROWS_AS(
        bond_coefficients(ball, bad, std::vector<int>{0}, BondAveraging::arithmetic, one),
        std::out_of_range);
}

TEST_CASE("friction angles are bounded below 90 degrees and counted", "[field][lognormal]") {
    const double deg = std::numbers::pi / 180;
    std::vector<double> phi{30 * deg, 79 * deg, 81 * deg, 690 * deg};
    CHECK(bound_friction_angles(phi) == 2);
    CHECK(phi[0] == 30 * deg);
    CHECK(phi[1] == 79 * deg);
    CHECK(phi[2] == kDefaultMaxFrictionAngleRad);
    CHECK(phi[3] == kDefaultMaxFrictionAngleRad);
    CHECK_THROWS_AS(bound_friction_angles(phi, 95 * deg), std::invalid_argument);
}
