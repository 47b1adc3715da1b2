// Weibull statistics of crushing strengths (docs/model.md 5).
//
// Two-parameter Weibull law of survival: P_s(sigma) = exp(-(sigma / sigma_c)^m), where m is the
// Weibull modulus and sigma_c the characteristic strength (the stress at P_s = 1/e ~ 37 %).
// Strengths may be in any unit; sigma_c comes back in the same unit (rftdem uses MPa).
#pragma once

#include <cstdint>
#include <limits>
#include <span>
#include <vector>

namespace rftdem::uq {

struct WeibullFit {
    double weibull_modulus = 0;          // m
    double characteristic_strength = 0;  // sigma_c, unit of the input strengths
    // Coefficient of determination of the linearised Weibull plot; least squares only
    // (NaN for maximum likelihood, which fits no line).
    double r_squared = std::numeric_limits<double>::quiet_NaN();
    int sample_size = 0;
};

struct ConfidenceInterval {
    double lower = std::numeric_limits<double>::quiet_NaN();
    double upper = std::numeric_limits<double>::quiet_NaN();
    bool contains(double value) const { return lower <= value && value <= upper; }
    double width() const { return upper - lower; }
};

// Percentile-bootstrap confidence intervals of both estimators.
struct WeibullIntervals {
    double confidence = 0;  // e.g. 0.95
    int resamples = 0;      // requested
    // Resamples actually used: a resample whose values are all equal has no Weibull fit
    // (m -> infinity) and is skipped; with N >= 10 distinct strengths this never happens in
    // practice (probability N^(1-N)).
    int resamples_used = 0;
    ConfidenceInterval lsq_weibull_modulus, lsq_characteristic_strength;
    ConfidenceInterval mle_weibull_modulus, mle_characteristic_strength;
};

// docs/model.md 5: sort the N strengths ascending, P_s,i = 1 - i/(N+1) for the i-th weakest, and
// fit y = ln(ln(1/P_s)) = m ln(sigma) - m ln(sigma_c) by ordinary least squares in x = ln(sigma).
// Throws std::invalid_argument for N < 2, a strength that is not finite and positive, or all
// strengths equal.
WeibullFit fit_weibull_least_squares(std::span<const double> strengths);

// Two-parameter maximum-likelihood estimate. m solves the profile equation
//   sum(s^m ln s) / sum(s^m) - 1/m - mean(ln s) = 0
// (monotone increasing in m, one root), then sigma_c = (sum(s^m) / N)^(1/m).
// Same preconditions as the least-squares fit. The estimate of m is biased upwards for small N
// (about +17 % at N = 10 and +5 % at N = 30 by Monte Carlo; cf. Thoman, Bain and Antle 1969); it is
// reported uncorrected.
WeibullFit fit_weibull_maximum_likelihood(std::span<const double> strengths);

// The median-unbiasing factor of the least-squares modulus: exp(E[ln(m_hat / m)]) over samples
// of n strengths drawn from a two-parameter Weibull law. The ratio m_hat / m does not depend
// on m or sigma_c (ln sigma is a location-scale family), so one fixed-seed Monte Carlo of
// `replicates` unit-exponential samples gives it for every law. It grows with n (0.83 at
// n = 10, 0.90 at 30, 0.95 at 120): a modulus estimated from 30 strengths is read against one
// from 120 by dividing the two factors. Throws std::invalid_argument for n < 3 or replicates < 10.
double lsq_modulus_bias(int n, int replicates = 4000);

// Percentile bootstrap: `resamples` resamples of size N drawn with replacement by a SplitMix64
// stream started from `seed` (so the result depends only on the data and the seed), both
// estimators fitted to each, and the (1-confidence)/2 and (1+confidence)/2 quantiles
// (linear interpolation between order statistics) of each parameter reported.
// The percentile interval inherits the MLE's bias: at N = 30 a nominal 90 % interval for m
// covers the true m about 83 % of the time (sigma_c: 88 %); see tests/uq/test_weibull.cpp.
// Throws std::invalid_argument for resamples < 10, confidence outside (0, 1), or data the fits
// refuse.
WeibullIntervals bootstrap_weibull(std::span<const double> strengths, int resamples,
                                   double confidence, std::uint64_t seed);

// The percentile interval of a bootstrap distribution: its (1-confidence)/2 and (1+confidence)/2
// quantiles, linear interpolation between order statistics. Sorts `values`.
ConfidenceInterval percentile_interval(std::vector<double>& values, double confidence);

// SplitMix64 (Steele, Lea and Flood 2014): a tiny, fast, deterministic 64-bit generator whose
// output depends only on the seed, on every platform and compiler.
class SplitMix64 {
  public:
    explicit SplitMix64(std::uint64_t seed) : state_(seed) {}

    std::uint64_t next() {
        std::uint64_t z = (state_ += 0x9e3779b97f4a7c15ULL);
        z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
        z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
        return z ^ (z >> 31);
    }
    // Uniform on the open interval (0, 1): 53 random bits, centred in their cell.
    double uniform_open() { return (static_cast<double>(next() >> 11) + 0.5) * 0x1.0p-53; }
    // Uniform integer in [0, n), n >= 1, without modulo bias (Lemire's multiply-shift with
    // rejection).
    std::uint64_t below(std::uint64_t n);

  private:
    std::uint64_t state_;
};

// Inverse CDF of the Weibull law: the strength whose failure probability is u, 0 < u < 1.
double weibull_quantile(double failure_probability, double weibull_modulus,
                        double characteristic_strength);

}  // namespace rftdem::uq
