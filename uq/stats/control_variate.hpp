// A control-variate (regression) estimator of the Weibull parameters (docs/model.md 5.3).
//
// A particle's strength follows cheap statistics of its own random field closely: the mean
// and the minimum of its ball coefficients, the mean of its weakest balls, the mean in the
// caps under the plates. Those cost a field draw, not a crush. With n crushed realizations
// (strength and statistics) and M >> n field draws (statistics only) of the same cell, the
// moments of Y = ln(sigma) are estimated by regression on X = ln(statistics):
//
//     Y = a + beta'X + e                                  (OLS on the n crushed pairs)
//     mean(Y) = Ybar_n + beta'(Xbar_M - Xbar_n)
//     var(Y)  = beta' S_M beta + s_e^2                    (S_M: covariance of the M draws,
//                                                          s_e^2 = RSS / (n - p - 1))
//
// and the Weibull parameters follow from the moments of ln(sigma) of a Weibull law,
// ln(sigma) = ln(sigma_c) + G / m with G standard Gumbel (minimum): E G = -gamma,
// var G = pi^2 / 6, so m = pi / (sqrt(6) sd(Y)) and sigma_c = exp(mean(Y) + gamma / m).
// The same moment estimator without the regression (plain Monte Carlo on the n crushes) is
// returned beside it, with intervals from the same bootstrap, so that the gain is measured on
// the same data: "plain realizations per crush" is (plain width / control-variate width)^2,
// the number of plain crushes one controlled crush is worth.
//
// The intervals are percentile-bootstrap ones, the crushes and the draws resampled apart.
// Measured on exact Weibull samples with a statistic correlated 0.93 with ln(sigma)
// (tests/uq/test_control_variate.cpp): a 95 % interval covers the true sigma_c 90 / 94 / 94 %
// of the time at n = 12 / 30 / 60 crushes and the true m 86 / 88 / 94 % (the plain moment
// estimate's m: 73 / 79 / 87 %); one controlled crush was worth 4.5 plain ones for sigma_c and
// 5.3 for m.
//
// Where the statistics explain little of the scatter (small COV, where round-off dominates),
// the regression only adds noise: below min_r_squared (adjusted R^2) the fit falls back to the
// plain estimate and says so.
#pragma once

#include <cstdint>
#include <limits>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "uq/stats/named_value.hpp"
#include "uq/stats/weibull.hpp"

namespace rftdem::uq {

// The statistics a field draw records for the control variate, in column order. Each is
// positive (a lognormal coefficient's mean, minimum, ...), and enters the regression as its
// logarithm.
//   mean      mean ball coefficient of the particle
//   min       smallest ball coefficient
//   low_mean  mean of the weakest 5 % of the balls (a smoothed minimum)
//   cap_mean  mean over the balls with |z| >= d/4, the caps under the plates where failure starts
const std::vector<std::string>& control_statistic_names();

// The control statistics of one particle from its ball coefficients and the balls' heights z
// above the particle's centre (the loading axis), in the order of control_statistic_names().
// Throws std::invalid_argument for empty or mismatched inputs.
std::vector<double> control_statistics(std::span<const double> ball_coefficient,
                                       std::span<const double> z, double diameter_m);

struct ControlVariateSettings {
    std::vector<int> controls;  // indices into the columns (control_statistic_names() by default)
    // The names of the statistics' columns, when they are not the field's (a low-fidelity
    // crush's strength, uq/report/multi_fidelity.hpp): empty means control_statistic_names().
    std::vector<std::string> column_names;
    double min_r_squared = 0.3;  // adjusted R^2 below which the estimate falls back to plain
    int resamples = 1000;        // bootstrap
    double confidence = 0.95;
    std::uint64_t seed = 1;
};

struct MomentWeibull {
    double weibull_modulus = std::numeric_limits<double>::quiet_NaN();
    double characteristic_strength = std::numeric_limits<double>::quiet_NaN();
    ConfidenceInterval weibull_modulus_interval, characteristic_strength_interval;
};

struct ControlVariateFit {
    bool used = false;           // false: fell back to plain (see reason)
    std::string reason;          // why it fell back (empty when used)
    int crushes = 0, draws = 0;  // n and M
    double r_squared = std::numeric_limits<double>::quiet_NaN();  // of the regression
    double adjusted_r_squared = std::numeric_limits<double>::quiet_NaN();
    MomentWeibull plain;       // moments of the n crushes alone
    MomentWeibull controlled;  // the regression estimate (equal to plain when not used)
    // (plain interval width / controlled width)^2 for sigma_c and for m; 1 when not used.
    double strength_equivalent_crushes = 1, modulus_equivalent_crushes = 1;
};

// Why a fit fell back to plain, as stored in the metric cv.fallback.
enum class Fallback { none = 0, weak_correlation = 1, too_few_crushes = 2, too_few_draws = 3 };
Fallback fallback_of(const ControlVariateFit&);

// The fit as summary metrics ("cv.used", "cv.characteristic_strength_mpa", ...), and back
// (nullopt when the metrics hold no control-variate fit); their units and descriptions.
std::vector<NamedValue> control_variate_metrics(const ControlVariateFit&);
std::optional<ControlVariateFit> control_variate_from_metrics(const std::vector<NamedValue>&);
struct MetricDoc {
    const char* name;
    const char* unit;
    const char* description;
};
const std::vector<MetricDoc>& control_variate_metric_docs();

// The moment estimate of Weibull parameters from mean and standard deviation of ln(sigma).
// NaN for a non-positive standard deviation.
void moment_weibull(double mean_log, double sd_log, double& weibull_modulus,
                    double& characteristic_strength);

// strengths[k] and crushed_statistics[k] (one row per crush, columns as control_statistic_names()
// or settings.column_names) belong to the same realization; draw_statistics are the M draws' rows
// (they may include the crushed realizations: the estimate's first-order variance,
// s^2 (1 - rho^2) / n + rho^2 s^2 / M, is the same for nested and for disjoint samples, so the
// two are resampled apart either way). Needs n >= 3 strengths; throws std::invalid_argument for
// rows of the wrong width, a control index out of range or a non-positive statistic.
ControlVariateFit fit_control_variate(std::span<const double> strengths,
                                      const std::vector<std::vector<double>>& crushed_statistics,
                                      const std::vector<std::vector<double>>& draw_statistics,
                                      const ControlVariateSettings& settings);

// The regression estimate of a mean (the regression estimator of survey sampling): y over n
// realizations regressed on p controls x (row k holds realization k's controls, used as they
// are), whose mean is known from M > n draws of the same controls:
//
//     mean(y) = ybar_n + beta'd,   d = xbar_M - xbar_n
//     se^2    = s_e^2 (1/n + d' Sxx^-1 d) + beta' S_M beta / M
//
// with Sxx the centred cross-products of the n rows of x, s_e^2 = RSS / (n - p - 1) and S_M the
// covariance of the draws; the interval is Student's t on n - p - 1 degrees of freedom. For a
// linear relation with normal residuals it is exact given the controls, but for the draws' own
// error (the last term, which only widens it). The plain mean and its t interval on n - 1
// degrees of freedom come beside it, from the same data. Falls back to the plain mean (and says
// why) for n < p + 3, M <= n, no spread in y, or an adjusted R^2 below min_adjusted_r_squared.
// Throws std::invalid_argument for n < 2, rows of unequal or zero width, non-finite values or
// a confidence outside (0, 1).
struct MeanEstimate {
    bool used = false;
    std::string reason;  // why it fell back (empty when used)
    int samples = 0, draws = 0;
    double adjusted_r_squared = std::numeric_limits<double>::quiet_NaN();
    double plain = std::numeric_limits<double>::quiet_NaN();
    ConfidenceInterval plain_interval;
    double value = std::numeric_limits<double>::quiet_NaN();  // equal to plain when not used
    ConfidenceInterval interval;
};
MeanEstimate control_variate_mean(std::span<const double> y,
                                  const std::vector<std::vector<double>>& x,
                                  const std::vector<std::vector<double>>& draws, double confidence,
                                  double min_adjusted_r_squared);

}  // namespace rftdem::uq
