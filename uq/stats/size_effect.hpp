// Size effect of the characteristic strength (docs/model.md 5): ln sigma_c = a + b ln d.
// Weibull weakest-link scaling predicts b = -3/m for volume-controlled failure.
#pragma once

#include <span>

#include "uq/stats/weibull.hpp"

namespace rftdem::uq {

struct SizeEffectFit {
    int sizes = 0;               // number of (d, sigma_c) points fitted
    int degrees_of_freedom = 0;  // sizes - 2
    double intercept = 0;        // a, in ln(unit of sigma_c) at d = 1 in the unit of d
    double slope = 0;            // b, dimensionless
    // Standard error of b and its two-sided t interval (Student t with sizes - 2 dof).
    // Two points determine the line exactly and leave no residual to estimate an error from:
    // then degrees_of_freedom = 0, slope_standard_error and slope_interval are NaN and
    // r_squared = 1.
    double slope_standard_error = 0;
    double confidence = 0;
    ConfidenceInterval slope_interval;
    double r_squared = 0;
};

// Ordinary least squares of ln sigma_c on ln d. Any consistent units (the slope does not
// depend on them). Throws std::invalid_argument for fewer than 2 points, mismatched lengths,
// non-positive or non-finite values, all diameters equal, or confidence outside (0, 1).
SizeEffectFit fit_size_effect(std::span<const double> diameters,
                              std::span<const double> characteristic_strengths,
                              double confidence = 0.95);

// Quantile of Student's t distribution with `degrees_of_freedom` >= 1: the t with
// P(T <= t) = p, 0 < p < 1. Inverts the CDF (regularised incomplete beta) by bisection to
// about 1e-12 relative.
double student_t_quantile(double p, int degrees_of_freedom);
// The mean of a sample and the half-width of its t interval at `confidence` (n >= 2).
std::pair<double, double> mean_with_t_half_width(const std::vector<double>& v, double confidence);

// P(T <= t) for Student's t with `degrees_of_freedom` >= 1.
double student_t_cdf(double t, int degrees_of_freedom);

}  // namespace rftdem::uq
