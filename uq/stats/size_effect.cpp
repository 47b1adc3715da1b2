#include "uq/stats/size_effect.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

namespace rftdem::uq {
namespace {

// Continued fraction of the regularised incomplete beta function I_x(a, b), evaluated by the
// modified Lentz method; converges fast for x < (a + 1) / (a + b + 2).
double incomplete_beta_fraction(double a, double b, double x) {
    constexpr double tiny = 1e-300;
    auto guard = [](double v) { return std::abs(v) < tiny ? tiny : v; };
    double c = 1.0;
    double d = 1.0 / guard(1.0 - (a + b) * x / (a + 1.0));
    double h = d;
    for (int m = 1; m <= 1000; ++m) {
        const double two_m = 2.0 * m;
        // even term d_2m = m (b - m) x / ((a + 2m - 1)(a + 2m))
        double term = m * (b - m) * x / ((a + two_m - 1.0) * (a + two_m));
        d = 1.0 / guard(1.0 + term * d);
        c = guard(1.0 + term / c);
        h *= d * c;
        // odd term d_2m+1 = -(a + m)(a + b + m) x / ((a + 2m)(a + 2m + 1))
        term = -(a + m) * (a + b + m) * x / ((a + two_m) * (a + two_m + 1.0));
        d = 1.0 / guard(1.0 + term * d);
        c = guard(1.0 + term / c);
        const double change = d * c;
        h *= change;
        if (std::abs(change - 1.0) < 1e-15) break;
    }
    return h;
}

double regularised_incomplete_beta(double a, double b, double x) {
    if (x <= 0) return 0;
    if (x >= 1) return 1;
    const double log_front =
        std::lgamma(a + b) - std::lgamma(a) - std::lgamma(b) + a * std::log(x) + b * std::log1p(-x);
    if (x < (a + 1.0) / (a + b + 2.0)) {
        return std::exp(log_front) * incomplete_beta_fraction(a, b, x) / a;
    }
    // symmetry I_x(a, b) = 1 - I_{1-x}(b, a)
    return 1.0 - std::exp(log_front) * incomplete_beta_fraction(b, a, 1.0 - x) / b;
}

void check_dof(int degrees_of_freedom, const char* who) {
    if (degrees_of_freedom < 1) {
        throw std::invalid_argument(std::string(who) + ": degrees of freedom must be >= 1, got " +
                                    std::to_string(degrees_of_freedom));
    }
}

}  // namespace

double student_t_cdf(double t, int degrees_of_freedom) {
    check_dof(degrees_of_freedom, "student_t_cdf");
    const double nu = degrees_of_freedom;
    // P(|T| > |t|) = I_{nu / (nu + t^2)}(nu / 2, 1 / 2)
    const double two_sided_tail = regularised_incomplete_beta(0.5 * nu, 0.5, nu / (nu + t * t));
    return t >= 0 ? 1.0 - 0.5 * two_sided_tail : 0.5 * two_sided_tail;
}

double student_t_quantile(double p, int degrees_of_freedom) {
    check_dof(degrees_of_freedom, "student_t_quantile");
    if (!(p > 0 && p < 1)) {
        throw std::invalid_argument("student_t_quantile: p must be in (0, 1), got " +
                                    std::to_string(p));
    }
    if (p < 0.5) return -student_t_quantile(1.0 - p, degrees_of_freedom);
    double lo = 0, hi = 1;
    while (student_t_cdf(hi, degrees_of_freedom) < p) {
        lo = hi;
        hi *= 2;
    }
    for (int iteration = 0; iteration < 200 && hi - lo > 1e-13 * hi; ++iteration) {
        const double mid = 0.5 * (lo + hi);
        if (student_t_cdf(mid, degrees_of_freedom) < p)
            lo = mid;
        else
            hi = mid;
    }
    return 0.5 * (lo + hi);
}

SizeEffectFit fit_size_effect(std::span<const double> diameters,
                              std::span<const double> characteristic_strengths, double confidence) {
    const std::size_t n = diameters.size();
    if (n != characteristic_strengths.size()) {
        throw std::invalid_argument("fit_size_effect: " + std::to_string(n) + " diameters but " +
                                    std::to_string(characteristic_strengths.size()) + " strengths");
    }
    if (n < 2) {
        throw std::invalid_argument("fit_size_effect: needs at least 2 particle sizes, got " +
                                    std::to_string(n));
    }
    if (!(confidence > 0 && confidence < 1)) {
        throw std::invalid_argument("fit_size_effect: confidence must be in (0, 1), got " +
                                    std::to_string(confidence));
    }
    std::vector<double> x(n), y(n);
    double sum_x = 0, sum_y = 0;
    for (std::size_t k = 0; k < n; ++k) {
        const double d = diameters[k], s = characteristic_strengths[k];
        if (!std::isfinite(d) || !(d > 0) || !std::isfinite(s) || !(s > 0)) {
            throw std::invalid_argument(
                "fit_size_effect: point " + std::to_string(k) + " (d = " + std::to_string(d) +
                ", sigma_c = " + std::to_string(s) + ") is not finite and positive");
        }
        x[k] = std::log(d);
        y[k] = std::log(s);
        sum_x += x[k];
        sum_y += y[k];
    }
    const double mean_x = sum_x / static_cast<double>(n);
    const double mean_y = sum_y / static_cast<double>(n);
    double sxx = 0, sxy = 0, syy = 0;
    for (std::size_t k = 0; k < n; ++k) {
        sxx += (x[k] - mean_x) * (x[k] - mean_x);
        sxy += (x[k] - mean_x) * (y[k] - mean_y);
        syy += (y[k] - mean_y) * (y[k] - mean_y);
    }
    if (!(sxx > 0)) {
        throw std::invalid_argument("fit_size_effect: all diameters are equal; no size effect");
    }

    SizeEffectFit fit;
    fit.sizes = static_cast<int>(n);
    fit.degrees_of_freedom = static_cast<int>(n) - 2;
    fit.confidence = confidence;
    fit.slope = sxy / sxx;
    fit.intercept = mean_y - fit.slope * mean_x;
    // All strengths equal: the flat line explains everything there is.
    fit.r_squared = syy > 0 ? sxy * sxy / (sxx * syy) : 1.0;
    if (fit.degrees_of_freedom == 0) {
        fit.r_squared = 1.0;
        fit.slope_standard_error = std::numeric_limits<double>::quiet_NaN();
        return fit;  // slope_interval stays NaN: see SizeEffectFit
    }
    // Residual sum of squares SSE = Syy - b Sxy; SE(b) = sqrt(SSE / (n - 2) / Sxx).
    const double sse = std::max(0.0, syy - fit.slope * sxy);
    fit.slope_standard_error = std::sqrt(sse / fit.degrees_of_freedom / sxx);
    const double t = student_t_quantile(0.5 * (1.0 + confidence), fit.degrees_of_freedom);
    fit.slope_interval = {fit.slope - t * fit.slope_standard_error,
                          fit.slope + t * fit.slope_standard_error};
    return fit;
}

// The mean of a sample and the half-width of its t interval at `confidence` (n >= 2).
std::pair<double, double> mean_with_t_half_width(const std::vector<double>& v, double confidence) {
    const auto n = static_cast<double>(v.size());
    double mean = 0, ss = 0;
    for (double x : v) mean += x;
    mean /= n;
    for (double x : v) ss += (x - mean) * (x - mean);
    const double se = std::sqrt(ss / (n - 1) / n);
    return {mean, student_t_quantile(0.5 * (1 + confidence), static_cast<int>(v.size()) - 1) * se};
}

}  // namespace rftdem::uq
