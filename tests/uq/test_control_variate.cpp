// The control-variate estimator (docs/model.md 5.3) on synthetic particles whose strength is an
// exact Weibull law and whose "field statistic" is a noisy copy of the strength's random part,
// with a known correlation: the estimate is consistent, its scatter shrinks by the factor the
// correlation predicts, its intervals cover, and it falls back to plain when the statistic is
// unrelated to the strength.
#include <catch2/catch.hpp>
#include <cmath>
#include <numbers>
#include <vector>

#include "uq/stats/control_variate.hpp"

using namespace rftdem::uq;

namespace {

constexpr double kModulus = 3.0, kSigmaC = 50.0;

struct Synthetic {
    std::vector<double> strengths;
    std::vector<std::vector<double>> crushed, draws;
};

double gaussian(SplitMix64& g) {
    return std::sqrt(-2 * std::log(g.uniform_open())) *
           std::cos(2 * std::numbers::pi * g.uniform_open());
}

// ln(sigma) = ln(sigma_c) + G / m with G = ln(Exp(1)), the standard Gumbel (minimum): sigma is
// Weibull(m, sigma_c) exactly. Statistic "mean" = exp(G + tau eps): corr(ln mean, ln sigma) =
// sd(G) / sqrt(var G + tau^2). The other three statistics are noise (independent of sigma).
// The first n of the M draws are the crushed ones, as in a study.
Synthetic make(int n, int m, double tau, std::uint64_t seed) {
    SplitMix64 g(seed);
    Synthetic s;
    for (int i = 0; i < m; ++i) {
        const double gumbel = std::log(-std::log(g.uniform_open()));
        const std::vector<double> stats{std::exp(gumbel + tau * gaussian(g)), std::exp(gaussian(g)),
                                        std::exp(gaussian(g)), std::exp(gaussian(g))};
        s.draws.push_back(stats);
        if (i < n) {
            s.strengths.push_back(kSigmaC * std::exp(gumbel / kModulus));
            s.crushed.push_back(stats);
        }
    }
    return s;
}

double variance(const std::vector<double>& v) {
    double mean = 0, ss = 0;
    for (double x : v) mean += x;
    mean /= static_cast<double>(v.size());
    for (double x : v) ss += (x - mean) * (x - mean);
    return ss / static_cast<double>(v.size() - 1);
}

}  // namespace

TEST_CASE("moment estimate of a Weibull law from the exact moments of ln sigma") {
    // E ln sigma = ln sigma_c - gamma / m, sd = pi / (sqrt 6 m): the inverse returns m, sigma_c.
    double m = 0, sc = 0;
    const double mean_log = std::log(kSigmaC) - std::numbers::egamma / kModulus;
    const double sd_log = std::numbers::pi / (std::sqrt(6.0) * kModulus);
    moment_weibull(mean_log, sd_log, m, sc);
    CHECK(m == Approx(kModulus).epsilon(1e-12));
    CHECK(sc == Approx(kSigmaC).epsilon(1e-12));
    moment_weibull(mean_log, 0.0, m, sc);
    CHECK(std::isnan(m));
}

TEST_CASE("control statistics of a particle's ball coefficients") {
    // 100 balls with coefficients 0.01, 0.02, ..., 1.00; z = +-0.5 d for the last 10 (the caps).
    std::vector<double> c, z;
    for (int i = 1; i <= 100; ++i) {
        c.push_back(0.01 * i);
        z.push_back(i > 90 ? (i % 2 ? 0.5e-3 : -0.5e-3) : 0.0);
    }
    const auto s = control_statistics(c, z, 1e-3);
    REQUIRE(s.size() == control_statistic_names().size());
    CHECK(s[0] == Approx(0.505));  // mean of 0.01..1.00
    CHECK(s[1] == Approx(0.01));   // min
    CHECK(s[2] == Approx(0.03));   // mean of the weakest 5: 0.01..0.05
    CHECK(s[3] == Approx(0.955));  // mean of 0.91..1.00, the balls with |z| >= d/4
    CHECK_THROWS_AS(control_statistics(c, std::vector<double>(3), 1e-3), std::invalid_argument);
}

TEST_CASE("control variate: consistent, and its scatter shrinks as the correlation predicts") {
    // tau = 0.5: rho^2 = (pi^2/6) / (pi^2/6 + 0.25) = 0.868. 300 replications of n = 30 crushes
    // and M = 3000 draws.
    const double var_g = std::numbers::pi * std::numbers::pi / 6, rho2 = var_g / (var_g + 0.25);
    ControlVariateSettings settings;
    settings.controls = {0};
    settings.resamples = 10;  // intervals are not looked at here
    std::vector<double> plain_m, cv_m, plain_s, cv_s;
    for (int r = 0; r < 300; ++r) {
        const auto s = make(30, 3000, 0.5, 1000 + static_cast<std::uint64_t>(r));
        const auto fit = fit_control_variate(s.strengths, s.crushed, s.draws, settings);
        REQUIRE(fit.used);
        plain_m.push_back(fit.plain.weibull_modulus);
        cv_m.push_back(fit.controlled.weibull_modulus);
        plain_s.push_back(std::log(fit.plain.characteristic_strength));
        cv_s.push_back(std::log(fit.controlled.characteristic_strength));
    }
    double mean_m = 0, mean_s = 0;
    for (double v : cv_m) mean_m += v / 300;
    for (double v : cv_s) mean_s += v / 300;
    // The moment estimate of m from 30 values is biased by a few per cent (1/sd is convex);
    // the controlled one, whose variance is mostly the well-known draw part, less. 5 % covers
    // the bias and the replication error (sd of the mean of 300: about 0.6 %).
    CHECK(mean_m == Approx(kModulus).epsilon(0.05));
    // ln sigma_c: unbiased to the replication error (sd of one estimate about 0.05 at n = 30
    // plain, so 0.01 is about 3 standard errors of the mean of 300 plain ones).
    CHECK(mean_s == Approx(std::log(kSigmaC)).margin(0.01));
    // The variance of ln sigma_c falls towards (1 - rho^2) = 0.13 of the plain one (the mean
    // part; the part through m falls less). Measured about 0.3; 0.5 leaves room for the
    // replication error of a variance ratio from 300 replications (about +-16 %).
    const double ratio_s = variance(cv_s) / variance(plain_s);
    CHECK(ratio_s < 0.5);
    CHECK(ratio_s > 1 - rho2 - 0.05);  // and no better than the correlation allows
    // m: its variance has a residual part estimated from n - 2 dof and a regression part;
    // the gain is smaller but real.
    CHECK(variance(cv_m) / variance(plain_m) < 0.7);
}

TEST_CASE("control variate: bootstrap intervals cover the true parameters") {
    ControlVariateSettings settings;
    settings.controls = {0};
    settings.resamples = 300;
    int cover_s = 0, cover_m = 0, trials = 150;
    double saved = 0;
    for (int r = 0; r < trials; ++r) {
        const auto s = make(30, 2000, 0.5, 5000 + static_cast<std::uint64_t>(r));
        const auto fit = fit_control_variate(s.strengths, s.crushed, s.draws, settings);
        cover_s += fit.controlled.characteristic_strength_interval.contains(kSigmaC);
        cover_m += fit.controlled.weibull_modulus_interval.contains(kModulus);
        saved += fit.strength_equivalent_crushes / trials;
    }
    // Nominal 95 %. Percentile bootstrap intervals from 30 values under-cover: measured over
    // 300 such trials, 94 % for sigma_c and 88 % for m (the plain moment estimate of m: 79 %).
    // The binomial sd of a coverage from 150 trials is about 2.5 %: sigma_c at least 88 %,
    // m at least 80 %.
    CHECK(cover_s >= 0.88 * trials);
    CHECK(cover_m >= 0.80 * trials);
    // Each controlled crush is worth several plain ones for sigma_c.
    CHECK(saved > 2.0);
}

TEST_CASE("control variate: falls back to plain when the statistic explains nothing") {
    ControlVariateSettings settings;
    settings.controls = {1, 2};  // pure noise
    settings.resamples = 50;
    const auto s = make(30, 2000, 0.5, 77);
    const auto fit = fit_control_variate(s.strengths, s.crushed, s.draws, settings);
    CHECK_FALSE(fit.used);
    CHECK(fit.reason.find("adjusted R^2") != std::string::npos);
    CHECK(fit.controlled.characteristic_strength == fit.plain.characteristic_strength);
    CHECK(fit.strength_equivalent_crushes == 1);
    // Too few crushes for the controls, or no more draws than crushes: plain, with the reason.
    const auto few = make(4, 2000, 0.5, 78);
    settings.controls = {0, 1};
    CHECK(fit_control_variate(few.strengths, few.crushed, few.draws, settings)
              .reason.find("too few") != std::string::npos);
    const auto same = make(30, 30, 0.5, 79);
    CHECK(fit_control_variate(same.strengths, same.crushed, same.draws, settings)
              .reason.find("not more") != std::string::npos);
    // Bad input is refused by name.
    auto bad = s;
    bad.draws[3][0] = -1;
    CHECK_THROWS_WITH(fit_control_variate(bad.strengths, bad.crushed, bad.draws, settings),
                      Catch::Contains("statistic 'mean'"));
}

// The regression estimate of a mean (the paired size-effect slope's control variate): y = mu +
// beta x + e with x, e normal, the first n of M draws of x being the samples'. Given the
// controls the interval is an exact t interval up to the draws' own error, so over 3000
// replicates a 95 % interval covers mu 95 % of the time; the binomial standard error of that
// share is 0.4 %, and 2 % allows 5 standard errors. With corr(x, y) = rho the estimate's
// scatter is sqrt(1 - rho^2) of the plain mean's, times a small-sample factor of about
// sqrt((n - 2) / (n - 3)) at one control: the measured ratio of standard deviations over the
// replicates must lie within 10 % of that (3000 replicates give the ratio to about 2 %).
TEST_CASE("control variate of a mean: t intervals that cover, and the scatter it removes") {
    constexpr double mu = -0.4, beta = 0.5, rho = 0.8;
    const double sd_e = beta * std::sqrt(1 - rho * rho) / rho;  // corr(x, y) = rho, sd(x) = 1
    for (int n : {8, 12, 30}) {
        SplitMix64 g(1000 + static_cast<std::uint64_t>(n));
        int covered = 0, covered_plain = 0, used = 0;
        double s_cv = 0, s_plain = 0;
        constexpr int reps = 3000, m = 2000;
        for (int rep = 0; rep < reps; ++rep) {
            std::vector<double> y;
            std::vector<std::vector<double>> x, draws;
            for (int i = 0; i < m; ++i) {
                const double xi = gaussian(g);
                draws.push_back({xi});
                if (i < n) {
                    x.push_back({xi});
                    y.push_back(mu + beta * xi + sd_e * gaussian(g));
                }
            }
            const auto e = control_variate_mean(y, x, draws, 0.95, -1e9);
            used += e.used ? 1 : 0;
            covered += e.interval.contains(mu) ? 1 : 0;
            covered_plain += e.plain_interval.contains(mu) ? 1 : 0;
            s_cv += (e.value - mu) * (e.value - mu);
            s_plain += (e.plain - mu) * (e.plain - mu);
        }
        INFO("n = " << n);
        CHECK(used == reps);
        CHECK(std::abs(covered / double(reps) - 0.95) < 0.02);
        CHECK(std::abs(covered_plain / double(reps) - 0.95) < 0.02);
        const double ratio = std::sqrt(s_cv / s_plain);
        const double expect = std::sqrt((1 - rho * rho) * (n - 2.0) / (n - 3.0));
        CHECK(std::abs(ratio / expect - 1) < 0.10);
    }
}

TEST_CASE("control variate of a mean: falls back to the plain mean, and says why") {
    SplitMix64 g(7);
    std::vector<double> y;
    std::vector<std::vector<double>> x, draws;
    for (int i = 0; i < 500; ++i) {
        const double xi = gaussian(g);
        draws.push_back({xi});
        if (i < 12) {
            x.push_back({xi});
            y.push_back(gaussian(g));  // unrelated to x
        }
    }
    // The sample adjusted R^2 of an unrelated control scatters about 0 with sd about 0.1 at
    // n = 12; a threshold of 0.5 lies 5 sd above.
    const auto e = control_variate_mean(y, x, draws, 0.95, 0.5);
    CHECK_FALSE(e.used);
    CHECK(e.reason.find("adjusted R^2") != std::string::npos);
    CHECK(e.value == e.plain);
    CHECK(e.interval.lower == e.plain_interval.lower);
    // Too few samples for one control (n < p + 3) and too few draws (M <= n).
    const std::vector<double> y3(y.begin(), y.begin() + 3);
    const std::vector<std::vector<double>> x3(x.begin(), x.begin() + 3);
    CHECK(control_variate_mean(y3, x3, draws, 0.95, 0).reason.find("too few") != std::string::npos);
    CHECK_FALSE(control_variate_mean(y, x, x, 0.95, 0).used);
    // Bad input throws instead of returning a number.
    CHECK_THROWS_AS(control_variate_mean(std::vector<double>{1.0}, {{1.0}}, draws, 0.95, 0),
                    std::invalid_argument);
    CHECK_THROWS_AS(control_variate_mean(y, x, {{1.0, 2.0}}, 0.95, 0), std::invalid_argument);
    CHECK_THROWS_AS(control_variate_mean(y, x, draws, 1.5, 0), std::invalid_argument);
}
