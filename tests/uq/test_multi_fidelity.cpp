// Multi-fidelity Monte Carlo (docs/model.md 5) on synthetic crushes: the reference strength
// is an exact Weibull law, the low fidelity a biased, noisy copy of it with a known
// correlation. The estimate does not inherit the low fidelity's bias, its intervals cover the
// true sigma_c, its scatter shrinks by the factor the correlation predicts, and files that
// cannot hold the same fields are refused with the reason.
#include <catch2/catch.hpp>
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>
#include <vector>

#include "uq/report/multi_fidelity.hpp"

using namespace rftdem::uq;

namespace {

constexpr double kModulus = 3.0, kSigmaC = 50.0, kBias = 1.08;

double gaussian(SplitMix64& g) {
    return std::sqrt(-2 * std::log(g.uniform_open())) *
           std::cos(2 * std::numbers::pi * g.uniform_open());
}

RealizationRecord crush(int realization, double sigma, std::int64_t steps) {
    RealizationRecord r;
    r.realization = realization;
    r.crushing_strength_mpa = sigma;
    r.diameter_m = 1.18e-3;
    r.steps = steps;
    r.bonds_total = 1000;
    r.wall_seconds = 1e-4 * static_cast<double>(steps);
    return r;
}

struct Pair {
    std::vector<RealizationRecord> high, low;
};

// ln sigma_high = ln sigma_c + G / m (G standard Gumbel, minimum); ln sigma_low = ln(kBias) +
// ln sigma_high + tau eps. n reference crushes (realizations 0..n-1), M low-fidelity ones
// (0..M-1), the low fidelity a quarter of the work.
Pair make(int n, int m, double tau, std::uint64_t seed) {
    SplitMix64 g(seed);
    Pair p;
    for (int i = 0; i < m; ++i) {
        const double high = kSigmaC * std::exp(std::log(-std::log(g.uniform_open())) / kModulus);
        const double low = kBias * high * std::exp(tau * gaussian(g));
        p.low.push_back(crush(i, low, 10'000));
        if (i < n) p.high.push_back(crush(i, high, 40'000));
    }
    return p;
}

// corr(ln sigma_low, ln sigma_high) = s / sqrt(s^2 + tau^2) with s = pi / (sqrt 6 m).
double correlation_of(double tau) {
    const double s = std::numbers::pi / (std::sqrt(6.0) * kModulus);
    return s / std::sqrt(s * s + tau * tau);
}

}  // namespace

TEST_CASE("multi-fidelity: the low fidelity's bias cancels and the scatter shrinks as predicted") {
    const Study study;  // one cell; both fidelities the same study
    const int n = 20, m = 100, trials = 150;
    const double tau = 0.15;  // rho = 0.94 at m = 3
    FidelityOptions options;
    options.resamples = 200;
    std::vector<double> plain, multi;
    double rho_sum = 0;
    int covered = 0;
    for (int t = 0; t < trials; ++t) {
        const Pair p = make(n, m, tau, 100 + static_cast<std::uint64_t>(t));
        options.seed = 7 + static_cast<std::uint64_t>(t);
        const auto cells = multi_fidelity(study, p.high, study, p.low, options);
        REQUIRE(cells.size() == 1);
        const FidelityCell& c = cells[0];
        REQUIRE(c.pairs == n);
        REQUIRE(c.low_crushes == m);
        REQUIRE(c.fit.used);
        // Work is steps x bonds: exactly a quarter here.
        CHECK(c.cost_ratio == Approx(0.25).epsilon(1e-12));
        rho_sum += c.correlation;
        plain.push_back(std::log(c.fit.plain.characteristic_strength));
        multi.push_back(std::log(c.fit.controlled.characteristic_strength));
        covered += c.fit.controlled.characteristic_strength_interval.contains(kSigmaC);
    }
    auto mean = [](const std::vector<double>& v) {
        double s = 0;
        for (double x : v) s += x;
        return s / static_cast<double>(v.size());
    };
    auto var = [&](const std::vector<double>& v) {
        const double mu = mean(v);
        double s = 0;
        for (double x : v) s += (x - mu) * (x - mu);
        return s / static_cast<double>(v.size() - 1);
    };
    const double rho = correlation_of(tau);
    // The mean correlation over 150 trials of 20 pairs: its sampling sd is about
    // (1 - rho^2) / sqrt(n) / sqrt(trials) = 0.002, and the sample correlation's own bias at
    // n = 20 is -rho (1 - rho^2) / (2 n) = -0.003; 0.015 is several of both.
    CHECK(rho_sum / trials == Approx(rho).margin(0.015));
    // The estimate is centred on the true sigma_c, not on kBias x sigma_c (8 % away): the spread
    // of ln sigma_c over the trials is about 0.03, so the mean over 150 trials is within 0.0025
    // of its centre; 0.015 allows the moment estimator's small-sample bias and rules out 0.077.
    CHECK(mean(multi) == Approx(std::log(kSigmaC)).margin(0.015));
    // The variance of the estimate of mean ln sigma shrinks to (1 - (1 - n / M) rho^2) of the
    // plain one; sigma_c also carries the sd through gamma / m, which the low fidelity explains
    // as well, so the same factor holds to first order. Measured over 150 trials, a variance
    // ratio has a relative sd of about sqrt(2 / 150) x sqrt(2) = 0.16; allow 40 %.
    const double predicted = 1 - (1 - static_cast<double>(n) / m) * rho * rho;
    CHECK(var(multi) / var(plain) == Approx(predicted).epsilon(0.4));
    CHECK(var(multi) < 0.5 * var(plain));
    // 95 % percentile-bootstrap intervals at n = 20: the binomial sd of the coverage over 150
    // trials is 1.8 %, and such intervals run a few percent short at small n; [0.86, 1]
    // allows both and fails an interval that ignored the low fidelity's own scatter (which
    // would cover far less, the estimate's variance being set by M's noise as well).
    CHECK(covered >= static_cast<int>(0.86 * trials));
}

TEST_CASE("multi-fidelity: the predicted saving and allocation of two models") {
    const Study study;
    const Pair p = make(30, 120, 0.05, 3);
    const auto c = multi_fidelity(study, p.high, study, p.low)[0];
    // (sqrt(1 - rho^2) + sqrt(w rho^2))^2 and M/n* = sqrt(rho^2 / (w (1 - rho^2))) with the
    // measured rho and w = 1/4, computed here independently.
    const double r2 = c.correlation * c.correlation;
    const double g = std::sqrt(1 - r2) + std::sqrt(0.25 * r2);
    CHECK(c.predicted_cost == Approx(g * g).epsilon(1e-12));
    CHECK(c.optimal_ratio == Approx(std::sqrt(r2 / (0.25 * (1 - r2)))).epsilon(1e-12));
    // The low fidelity's bias is measured on the pairs: exp(mean of tau eps) around 1.08, with
    // sd tau / sqrt(30) = 0.009 of the log; 4 sd.
    CHECK(c.low_bias == Approx(kBias).epsilon(0.04));
    CHECK(c.measured_saving > 1);
    const std::string table = multi_fidelity_table({c});
    CHECK(table.find("d=1.18mm") != std::string::npos);
}

TEST_CASE("multi-fidelity: files that cannot hold the same fields are refused") {
    const Pair p = make(10, 40, 0.05, 5);
    Study high, low;
    low.study.seed = high.study.seed + 1;
    CHECK_THROWS_WITH(multi_fidelity(high, p.high, low, p.low),
                      Catch::Contains("study.seed differs"));
    low = high;
    low.field.sof_m[0] *= 2;
    CHECK_THROWS_WITH(multi_fidelity(high, p.high, low, p.low),
                      Catch::Contains("field.sof_m differs"));
    low = high;
    low.specimen.diameters_mm = {1.18, 1.8};
    CHECK_THROWS_WITH(multi_fidelity(high, p.high, low, p.low), Catch::Contains("cells"));
    // A low fidelity with no more crushes than the pairs gives the control's mean no more
    // information than the pairs hold.
    CHECK_THROWS_WITH(multi_fidelity(high, p.high, high, p.high),
                      Catch::Contains("needs more realizations"));
    // A loading key may differ: that is what a low fidelity is.
    low = high;
    low.loading.plate_velocity_m_per_s *= 4;
    CHECK_NOTHROW(multi_fidelity(high, p.high, low, p.low));
}
