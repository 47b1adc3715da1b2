// Weibull estimators (docs/model.md 5) against hand-computed values and against samples drawn from
// a known Weibull law.
#include <algorithm>
#include <array>
#include <catch2/catch.hpp>
#include <cmath>
#include <random>
#include <stdexcept>
#include <vector>

#include "uq/stats/weibull.hpp"

using namespace rftdem::uq;
using Catch::Matchers::WithinAbs;
using Catch::Matchers::WithinRel;

namespace {

constexpr double true_modulus = 2.5;
constexpr double true_characteristic_mpa = 46.0;

// Inverse-CDF sample of the Weibull law from SplitMix64.
std::vector<double> weibull_sample(std::size_t n, std::uint64_t seed) {
    SplitMix64 generator(seed);
    std::vector<double> sample(n);
    for (double& s : sample) {
        s = weibull_quantile(generator.uniform_open(), true_modulus, true_characteristic_mpa);
    }
    return sample;
}

// Weibull log-likelihood, written independently of the estimator (which solves the profile
// equation instead): ln L = sum[ln m - m ln c + (m - 1) ln s - (s / c)^m].
double log_likelihood(const std::vector<double>& s, double m, double c) {
    double sum = 0;
    for (double v : s)
        sum += std::log(m) - m * std::log(c) + (m - 1) * std::log(v) - std::pow(v / c, m);
    return sum;
}

}  // namespace

TEST_CASE("least squares reproduces a 4-point fit computed by hand", "[weibull]") {
    // Strengths e^1..e^4, given out of order to exercise the sort; x = ln s = 1, 2, 3, 4.
    // P_s,i = 1 - i/5 = 0.8, 0.6, 0.4, 0.2, y = ln(-ln P_s) = -1.499940, -0.671727, -0.087422,
    // 0.475885. x_mean = 2.5, Sxx = 5, y_mean = -1.783204 / 4 = -0.445801,
    // Sxy = -1.5(-1.499940) - 0.5(-0.671727) + 0.5(-0.087422) + 1.5(0.475885) = 3.255890,
    // m = Sxy / Sxx = 0.651178, intercept = y_mean - m x_mean = -2.073746,
    // sigma_c = exp(2.073746 / 0.651178) = exp(3.184607) = 24.1578,
    // Syy = 2.935146 - 4 (0.445801)^2 = 2.140192, R^2 = Sxy^2 / (Sxx Syy) = 0.990642.
    // Tolerance 1e-5 relative: the hand values carry 6-7 significant digits.
    const std::array<double, 4> strengths{std::exp(3.0), std::exp(1.0), std::exp(4.0),
                                          std::exp(2.0)};
    const WeibullFit fit = fit_weibull_least_squares(strengths);
    CHECK(fit.sample_size == 4);
    CHECK_THAT(fit.weibull_modulus, WithinRel(0.651178, 1e-5));
    CHECK_THAT(fit.characteristic_strength, WithinRel(24.1578, 1e-5));
    CHECK_THAT(fit.r_squared, WithinRel(0.990642, 1e-5));
}

TEST_CASE("least squares through two points is exact", "[weibull]") {
    // s = 1, e: P_s = 2/3, 1/3, y = ln(ln 1.5) = -0.902720, ln(ln 3) = 0.094048; x = 0, 1.
    // m = 0.094048 + 0.902720 = 0.996768; intercept = y(x = 0) = -0.902720,
    // sigma_c = exp(0.902720 / 0.996768) = exp(0.905647) = 2.47353; R^2 = 1 for two points.
    const std::array<double, 2> strengths{std::exp(1.0), 1.0};
    const WeibullFit fit = fit_weibull_least_squares(strengths);
    CHECK_THAT(fit.weibull_modulus, WithinRel(0.996768, 1e-5));
    CHECK_THAT(fit.characteristic_strength, WithinRel(2.47353, 1e-5));
    CHECK_THAT(fit.r_squared, WithinRel(1.0, 1e-12));
}

TEST_CASE("maximum likelihood of two points solves u tanh(u/2) = 2", "[weibull]") {
    // s = 1, e, so ln s = 0, 1 and mean ln s = 1/2. The profile equation
    //   e^m / (1 + e^m) - 1/m - 1/2 = 0  <=>  (1/2) tanh(m/2) = 1/m  <=>  m tanh(m/2) = 2.
    // By hand (bisection on a calculator): m = 2.4 gives 2.4 tanh(1.2) = 2.4 (0.833655) =
    // 2.000771 > 2; m = 2.399 gives 1.999571 < 2; ... converging to m = 2.399357.
    // Then sigma_c = ((1 + e^m) / 2)^(1/m) = (12.01609 / 2)^(1/2.399357) = 6.00805^0.416778
    // = exp(0.416778 * 1.793100) = 2.11134.
    const std::array<double, 2> strengths{1.0, std::exp(1.0)};
    const WeibullFit fit = fit_weibull_maximum_likelihood(strengths);
    CHECK_THAT(fit.weibull_modulus, WithinRel(2.399357, 1e-6));
    CHECK_THAT(fit.characteristic_strength, WithinRel(2.11134, 1e-5));
    CHECK(std::isnan(fit.r_squared));
}

TEST_CASE("maximum likelihood maximises the likelihood of a 5-point set", "[weibull]") {
    // No closed form for 5 points, so check the defining property with an independent
    // likelihood: any step of 1e-3 relative in m or sigma_c (or both) lowers ln L.
    const std::vector<double> strengths{31.0, 58.5, 40.2, 47.9, 22.4};
    const WeibullFit fit = fit_weibull_maximum_likelihood(strengths);
    const double m = fit.weibull_modulus, c = fit.characteristic_strength;
    const double best = log_likelihood(strengths, m, c);
    for (double dm : {-1e-3, 0.0, 1e-3}) {
        for (double dc : {-1e-3, 0.0, 1e-3}) {
            if (dm == 0 && dc == 0) continue;
            CHECK(log_likelihood(strengths, m * (1 + dm), c * (1 + dc)) < best);
        }
    }
    // And sigma_c = (sum s^m / N)^(1/m) exactly (the stationarity condition in sigma_c).
    double sum = 0;
    for (double s : strengths) sum += std::pow(s, m);
    CHECK_THAT(c, WithinRel(std::pow(sum / 5.0, 1.0 / m), 1e-12));
}

TEST_CASE("bad input is refused with a clear message", "[weibull]") {
    const std::array<double, 1> one{40.0};
    const std::array<double, 3> with_zero{40.0, 0.0, 30.0};
    const std::array<double, 3> with_nan{40.0, std::nan(""), 30.0};
    const std::array<double, 3> equal{40.0, 40.0, 40.0};
    CHECK_THROWS_AS(fit_weibull_least_squares(one), std::invalid_argument);
    CHECK_THROWS_AS(fit_weibull_maximum_likelihood(one), std::invalid_argument);
    CHECK_THROWS_WITH(fit_weibull_least_squares(with_zero),
                      Catch::Contains("finite positive strengths"));
    CHECK_THROWS_AS(fit_weibull_maximum_likelihood(with_nan), std::invalid_argument);
    CHECK_THROWS_WITH(fit_weibull_maximum_likelihood(equal), Catch::Contains("all strengths"));
    const std::array<double, 3> fine{40.0, 50.0, 30.0};
    CHECK_THROWS_AS(bootstrap_weibull(fine, 5, 0.95, 1), std::invalid_argument);
    CHECK_THROWS_AS(bootstrap_weibull(fine, 100, 1.0, 1), std::invalid_argument);
}

TEST_CASE("N = 1000 from Weibull(m = 2.5, sigma_c = 46 MPa) is recovered", "[weibull]") {
    const std::vector<double> sample = weibull_sample(1000, 20011);
    // MLE: the asymptotic covariance of the MLE (inverse Fisher information) has
    // var(m) = 6 m^2 / (pi^2 N): ln s is Gumbel with scale 1/m, whose scale MLE has variance
    // 6 (1/m)^2 / (pi^2 N), and the delta method multiplies it by m^4. So sd(m) = 0.780 m /
    // sqrt(N) = 0.0617. For sigma_c, var(ln sigma_c) = (1 + 6 (1 - gamma)^2 / pi^2) / (m^2 N),
    // sd(sigma_c) = 1.053 sigma_c / (m sqrt(N)) = 0.613 MPa. Four standard deviations: a
    // random seed fails with probability 6e-5.
    const WeibullFit mle = fit_weibull_maximum_likelihood(sample);
    CHECK(std::abs(mle.weibull_modulus - true_modulus) < 4 * 0.0617);
    CHECK(std::abs(mle.characteristic_strength - true_characteristic_mpa) < 4 * 0.613);
    // LSQ on P_s = 1 - i/(N+1): a 400-replicate Monte Carlo (numpy, independent code) gave
    // mean m = 2.473 (bias -0.027), sd 0.082, sd(sigma_c) = 0.64 MPa and R^2 >= 0.973 in
    // every replicate (mean 0.9966). Bound: |bias| + 4 sd.
    const WeibullFit lsq = fit_weibull_least_squares(sample);
    CHECK(std::abs(lsq.weibull_modulus - true_modulus) < 0.027 + 4 * 0.082);
    CHECK(std::abs(lsq.characteristic_strength - true_characteristic_mpa) < 4 * 0.64);
    CHECK(lsq.r_squared > 0.97);
    // The 95 % bootstrap intervals of both estimators cover the truth, and the MLE interval
    // for m is about 2 (1.96) (0.0617) = 0.242 wide: the width of a percentile interval
    // from 400 resamples scatters by ~7 %, and the bootstrap's own sd estimate by ~5 % at
    // N = 1000, so within 25 % (3 sd).
    const WeibullIntervals ci = bootstrap_weibull(sample, 400, 0.95, 7);
    CHECK(ci.resamples_used == 400);
    CHECK(ci.mle_weibull_modulus.contains(true_modulus));
    CHECK(ci.mle_characteristic_strength.contains(true_characteristic_mpa));
    CHECK(ci.lsq_weibull_modulus.contains(true_modulus));
    CHECK(ci.lsq_characteristic_strength.contains(true_characteristic_mpa));
    CHECK_THAT(ci.mle_weibull_modulus.width(), WithinRel(2 * 1.96 * 0.0617, 0.25));
}

TEST_CASE("N = 30 from Weibull(m = 2.5, sigma_c = 46 MPa) is recovered", "[weibull]") {
    const std::vector<double> sample = weibull_sample(30, 4637);
    const WeibullIntervals ci = bootstrap_weibull(sample, 1000, 0.95, 11);
    CHECK(ci.resamples_used == 1000);
    // The point estimates lie inside their own intervals, and the intervals cover the truth.
    const WeibullFit mle = fit_weibull_maximum_likelihood(sample);
    const WeibullFit lsq = fit_weibull_least_squares(sample);
    CHECK(ci.mle_weibull_modulus.contains(mle.weibull_modulus));
    CHECK(ci.lsq_weibull_modulus.contains(lsq.weibull_modulus));
    CHECK(ci.mle_weibull_modulus.contains(true_modulus));
    CHECK(ci.mle_characteristic_strength.contains(true_characteristic_mpa));
    CHECK(ci.lsq_weibull_modulus.contains(true_modulus));
    CHECK(ci.lsq_characteristic_strength.contains(true_characteristic_mpa));
    // sigma_c is known to about 1.053 / (m sqrt(N)) = 7.7 % (sd), so the 95 % interval spans
    // about +-15 %: it must lie within +-35 % of the truth (more than 4 sd) and be narrower
    // than 2 * 35 %.
    CHECK(ci.mle_characteristic_strength.lower > 0.65 * true_characteristic_mpa);
    CHECK(ci.mle_characteristic_strength.upper < 1.35 * true_characteristic_mpa);
}

TEST_CASE("bootstrap intervals cover the truth at their known rate", "[weibull]") {
    // 400 independent samples of N = 30, a 90 % percentile interval of the MLE from 300
    // resamples each. The percentile bootstrap undercovers m at this N, because the MLE of m is
    // biased upwards (~5 % at N = 30) and the bootstrap doubles the shift: an independent
    // numpy Monte Carlo (1000 samples, same design) found coverage 0.835 for m and 0.88 for
    // sigma_c. Binomial sd over 400 samples: sqrt(0.835 * 0.165 / 400) = 0.019 and
    // sqrt(0.88 * 0.12 / 400) = 0.016; accept 4 sd around those rates.
    const int samples = 400;
    int covered_m = 0, covered_c = 0;
    for (int k = 0; k < samples; ++k) {
        const std::vector<double> sample = weibull_sample(30, 1000 + k);
        const WeibullIntervals ci = bootstrap_weibull(sample, 300, 0.90, 5000 + k);
        covered_m += ci.mle_weibull_modulus.contains(true_modulus);
        covered_c += ci.mle_characteristic_strength.contains(true_characteristic_mpa);
    }
    const double rate_m = static_cast<double>(covered_m) / samples;
    const double rate_c = static_cast<double>(covered_c) / samples;
    CHECK_THAT(rate_m, WithinAbs(0.835, 4 * 0.019));
    CHECK_THAT(rate_c, WithinAbs(0.88, 4 * 0.016));
}

TEST_CASE("the bootstrap depends on the seed only", "[weibull]") {
    const std::vector<double> sample = weibull_sample(20, 3);
    const WeibullIntervals a = bootstrap_weibull(sample, 200, 0.9, 42);
    const WeibullIntervals b = bootstrap_weibull(sample, 200, 0.9, 42);
    const WeibullIntervals c = bootstrap_weibull(sample, 200, 0.9, 43);
    CHECK(a.mle_weibull_modulus.lower == b.mle_weibull_modulus.lower);
    CHECK(a.lsq_characteristic_strength.upper == b.lsq_characteristic_strength.upper);
    CHECK(a.mle_weibull_modulus.lower != c.mle_weibull_modulus.lower);
    CHECK(a.mle_weibull_modulus.lower < a.mle_weibull_modulus.upper);
}

TEST_CASE("SplitMix64 draws uniformly", "[weibull]") {
    // Mean of 1e5 uniforms: sd = sqrt(1/12 / 1e5) = 9.1e-4; 5 sd.
    SplitMix64 generator(123);
    double sum = 0;
    for (int k = 0; k < 100000; ++k) sum += generator.uniform_open();
    CHECK(std::abs(sum / 1e5 - 0.5) < 5 * 9.1e-4);
    // below(n) covers [0, n): each of 7 cells expects 1e4 of 7e4, sd sqrt(1e4 * 6/7) = 93; 5 sd.
    std::array<int, 7> counts{};
    for (int k = 0; k < 70000; ++k) ++counts[generator.below(7)];
    for (int count : counts) CHECK(std::abs(count - 10000) < 5 * 93);
}

TEST_CASE("the least-squares bias factor matches an independent Monte Carlo", "[weibull]") {
    // Independently: a different generator (mt19937_64), Weibull samples with m = 2.5 rather
    // than unit exponentials, and the plot fitted here by the normal equations. The two
    // estimates of E[ln(m_hat / m)] each have a standard error of sd / sqrt(replicates), sd
    // about 0.3 at n = 10 and 0.1 at n = 120; with 4000 replicates each, their difference has an
    // SE below 0.007 at n = 10, so 0.03 (4 SE) on the factor cannot fail by chance in practice.
    std::mt19937_64 engine(20261215);
    std::uniform_real_distribution<double> uniform(0.0, 1.0);
    auto independent = [&](int n) {
        const int replicates = 4000;
        double sum = 0;
        std::vector<double> s(static_cast<std::size_t>(n));
        for (int r = 0; r < replicates; ++r) {
            for (auto& v : s)
                v = 46.0 * std::pow(-std::log(1.0 - uniform(engine)), 1 / true_modulus);
            std::sort(s.begin(), s.end());
            double sx = 0, sy = 0, sxx = 0, sxy = 0;
            for (int i = 0; i < n; ++i) {
                const double x = std::log(s[static_cast<std::size_t>(i)]);
                const double y = std::log(-std::log(1.0 - (i + 1.0) / (n + 1.0)));
                sx += x, sy += y, sxx += x * x, sxy += x * y;
            }
            sum += std::log((n * sxy - sx * sy) / (n * sxx - sx * sx) / true_modulus);
        }
        return std::exp(sum / replicates);
    };
    for (int n : {10, 30, 120}) {
        INFO("n = " << n);
        CHECK_THAT(lsq_modulus_bias(n), WithinAbs(independent(n), 0.03));
    }
    // The steering the calibration takes from it: the factor grows with n.
    CHECK(lsq_modulus_bias(12) < lsq_modulus_bias(30));
    CHECK(lsq_modulus_bias(30) < lsq_modulus_bias(120));
    CHECK_THROWS_AS(lsq_modulus_bias(2), std::invalid_argument);
}
