#include "uq/stats/weibull.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

namespace rftdem::uq {
namespace {

void check_strengths(std::span<const double> strengths, const char* who) {
    if (strengths.size() < 2) {
        throw std::invalid_argument(std::string(who) + ": needs at least 2 strengths, got " +
                                    std::to_string(strengths.size()));
    }
    for (std::size_t i = 0; i < strengths.size(); ++i) {
        const double s = strengths[i];
        if (!std::isfinite(s) || !(s > 0)) {
            throw std::invalid_argument(std::string(who) + ": strength " + std::to_string(i) +
                                        " is " + std::to_string(s) +
                                        "; Weibull statistics need finite positive strengths");
        }
    }
    const auto [lo, hi] = std::minmax_element(strengths.begin(), strengths.end());
    if (*lo == *hi) {
        throw std::invalid_argument(std::string(who) +
                                    ": all strengths are equal; the Weibull modulus is infinite");
    }
}

// Fits without the input checks, for the bootstrap loop (its resamples are checked there).
WeibullFit least_squares_unchecked(std::vector<double>& strengths) {
    std::sort(strengths.begin(), strengths.end());
    const std::size_t n = strengths.size();
    double sum_x = 0, sum_y = 0;
    std::vector<double> x(n), y(n);
    for (std::size_t k = 0; k < n; ++k) {
        const double i = static_cast<double>(k + 1);
        const double survival = 1.0 - i / (static_cast<double>(n) + 1.0);  // docs/model.md 5
        x[k] = std::log(strengths[k]);
        y[k] = std::log(-std::log(survival));
        sum_x += x[k];
        sum_y += y[k];
    }
    const double mean_x = sum_x / static_cast<double>(n);
    const double mean_y = sum_y / static_cast<double>(n);
    double sxx = 0, sxy = 0, syy = 0;
    for (std::size_t k = 0; k < n; ++k) {
        const double dx = x[k] - mean_x, dy = y[k] - mean_y;
        sxx += dx * dx;
        sxy += dx * dy;
        syy += dy * dy;
    }
    WeibullFit fit;
    fit.sample_size = static_cast<int>(n);
    fit.weibull_modulus = sxy / sxx;
    const double intercept = mean_y - fit.weibull_modulus * mean_x;  // = -m ln(sigma_c)
    fit.characteristic_strength = std::exp(-intercept / fit.weibull_modulus);
    fit.r_squared = sxy * sxy / (sxx * syy);
    return fit;
}

// Profile score g(m) = sum(w x)/sum(w) - 1/m - mean(x) with w = exp(m x), x = ln(s / s_max) <= 0
// (the shift by ln s_max cancels in g and keeps exp() from overflowing), and its derivative
// g'(m) = weighted variance of x + 1/m^2 > 0.
struct ProfileScore {
    double value, derivative;
};

ProfileScore profile_score(const std::vector<double>& x, double mean_x, double m) {
    double sw = 0, swx = 0, swxx = 0;
    for (double xi : x) {
        const double w = std::exp(m * xi);
        sw += w;
        swx += w * xi;
        swxx += w * xi * xi;
    }
    const double wmean = swx / sw;
    const double wvar = std::max(0.0, swxx / sw - wmean * wmean);
    return {wmean - 1.0 / m - mean_x, wvar + 1.0 / (m * m)};
}

WeibullFit maximum_likelihood_unchecked(std::span<const double> strengths) {
    const std::size_t n = strengths.size();
    const double s_max = *std::max_element(strengths.begin(), strengths.end());
    std::vector<double> x(n);
    double sum_x = 0, sum_xx = 0;
    for (std::size_t k = 0; k < n; ++k) {
        x[k] = std::log(strengths[k] / s_max);
        sum_x += x[k];
        sum_xx += x[k] * x[k];
    }
    const double mean_x = sum_x / static_cast<double>(n);
    const double sd_x = std::sqrt(std::max(0.0, sum_xx / static_cast<double>(n) - mean_x * mean_x));

    // g(0+) = -inf and g(inf) = -mean(x) > 0, so a bracket exists. Start from the moment
    // estimate m0 = pi / (sqrt(6) sd(ln s)) (ln s of a Weibull variable is a Gumbel variable
    // with sd pi / (sqrt(6) m)) and widen by doubling or halving.
    double m = 1.2825498301618641 / sd_x;  // pi / sqrt(6)
    double lo = m, hi = m;
    while (profile_score(x, mean_x, lo).value > 0) lo *= 0.5;
    while (profile_score(x, mean_x, hi).value < 0) hi *= 2.0;

    // Safeguarded Newton: a Newton step that leaves the bracket becomes a bisection.
    for (int iteration = 0; iteration < 200; ++iteration) {
        const ProfileScore g = profile_score(x, mean_x, m);
        if (g.value < 0)
            lo = m;
        else
            hi = m;
        double next = m - g.value / g.derivative;
        if (!(next > lo && next < hi)) next = 0.5 * (lo + hi);
        const bool converged = std::abs(next - m) <= 1e-14 * m || hi - lo <= 1e-14 * m;
        m = next;
        if (converged) break;
    }

    double sw = 0;
    for (double xi : x) sw += std::exp(m * xi);
    WeibullFit fit;
    fit.sample_size = static_cast<int>(n);
    fit.weibull_modulus = m;
    // sigma_c = (sum s^m / N)^(1/m) = s_max (sum exp(m x) / N)^(1/m)
    fit.characteristic_strength = s_max * std::pow(sw / static_cast<double>(n), 1.0 / m);
    return fit;
}

// Sample quantile by linear interpolation between order statistics (Hyndman-Fan type 7, the
// default of R and numpy): position p (n - 1) in the sorted values.
double quantile_sorted(const std::vector<double>& sorted, double p) {
    const double position = p * static_cast<double>(sorted.size() - 1);
    const auto below = static_cast<std::size_t>(std::floor(position));
    const std::size_t above = std::min(below + 1, sorted.size() - 1);
    const double fraction = position - static_cast<double>(below);
    return sorted[below] + fraction * (sorted[above] - sorted[below]);
}

}  // namespace

ConfidenceInterval percentile_interval(std::vector<double>& values, double confidence) {
    std::sort(values.begin(), values.end());
    return {quantile_sorted(values, 0.5 * (1.0 - confidence)),
            quantile_sorted(values, 0.5 * (1.0 + confidence))};
}

std::uint64_t SplitMix64::below(std::uint64_t n) {
    // Lemire (2019), "Fast random integer generation in an interval".
    unsigned __int128 product = static_cast<unsigned __int128>(next()) * n;
    auto low = static_cast<std::uint64_t>(product);
    if (low < n) {
        const std::uint64_t threshold = (0 - n) % n;
        while (low < threshold) {
            product = static_cast<unsigned __int128>(next()) * n;
            low = static_cast<std::uint64_t>(product);
        }
    }
    return static_cast<std::uint64_t>(product >> 64);
}

double weibull_quantile(double failure_probability, double weibull_modulus,
                        double characteristic_strength) {
    if (!(failure_probability > 0 && failure_probability < 1)) {
        throw std::invalid_argument("weibull_quantile: failure probability must be in (0, 1)");
    }
    // P_f = 1 - exp(-(s / sigma_c)^m)  <=>  s = sigma_c (-ln(1 - P_f))^(1/m)
    return characteristic_strength *
           std::pow(-std::log1p(-failure_probability), 1.0 / weibull_modulus);
}

WeibullFit fit_weibull_least_squares(std::span<const double> strengths) {
    check_strengths(strengths, "fit_weibull_least_squares");
    std::vector<double> sorted(strengths.begin(), strengths.end());
    return least_squares_unchecked(sorted);
}

WeibullFit fit_weibull_maximum_likelihood(std::span<const double> strengths) {
    check_strengths(strengths, "fit_weibull_maximum_likelihood");
    return maximum_likelihood_unchecked(strengths);
}

double lsq_modulus_bias(int n, int replicates) {
    if (n < 3)
        throw std::invalid_argument("lsq_modulus_bias: needs n >= 3, got " + std::to_string(n));
    if (replicates < 10)
        throw std::invalid_argument("lsq_modulus_bias: needs at least 10 replicates, got " +
                                    std::to_string(replicates));
    SplitMix64 generator(0x5eed0f1ab5ULL + static_cast<std::uint64_t>(n));
    std::vector<double> sample(static_cast<std::size_t>(n));
    double sum_log = 0;
    for (int r = 0; r < replicates; ++r) {
        // m = 1, sigma_c = 1: the strengths are unit exponentials.
        for (auto& v : sample) v = -std::log(generator.uniform_open());
        sum_log += std::log(least_squares_unchecked(sample).weibull_modulus);
    }
    return std::exp(sum_log / replicates);
}

WeibullIntervals bootstrap_weibull(std::span<const double> strengths, int resamples,
                                   double confidence, std::uint64_t seed) {
    check_strengths(strengths, "bootstrap_weibull");
    if (resamples < 10) {
        throw std::invalid_argument("bootstrap_weibull: needs at least 10 resamples, got " +
                                    std::to_string(resamples));
    }
    if (!(confidence > 0 && confidence < 1)) {
        throw std::invalid_argument("bootstrap_weibull: confidence must be in (0, 1), got " +
                                    std::to_string(confidence));
    }
    const std::size_t n = strengths.size();
    SplitMix64 generator(seed);
    std::vector<double> resample(n);
    std::vector<double> lsq_m, lsq_sc, mle_m, mle_sc;
    lsq_m.reserve(resamples);
    lsq_sc.reserve(resamples);
    mle_m.reserve(resamples);
    mle_sc.reserve(resamples);
    for (int r = 0; r < resamples; ++r) {
        bool all_equal = true;
        for (std::size_t k = 0; k < n; ++k) {
            resample[k] = strengths[generator.below(n)];
            all_equal = all_equal && resample[k] == resample[0];
        }
        if (all_equal) continue;  // no finite Weibull fit; see WeibullIntervals::resamples_used
        const WeibullFit mle = maximum_likelihood_unchecked(resample);
        const WeibullFit lsq = least_squares_unchecked(resample);  // sorts resample
        lsq_m.push_back(lsq.weibull_modulus);
        lsq_sc.push_back(lsq.characteristic_strength);
        mle_m.push_back(mle.weibull_modulus);
        mle_sc.push_back(mle.characteristic_strength);
    }
    WeibullIntervals intervals;
    intervals.confidence = confidence;
    intervals.resamples = resamples;
    intervals.resamples_used = static_cast<int>(lsq_m.size());
    if (lsq_m.empty()) return intervals;  // only possible for tiny N; intervals stay NaN
    intervals.lsq_weibull_modulus = percentile_interval(lsq_m, confidence);
    intervals.lsq_characteristic_strength = percentile_interval(lsq_sc, confidence);
    intervals.mle_weibull_modulus = percentile_interval(mle_m, confidence);
    intervals.mle_characteristic_strength = percentile_interval(mle_sc, confidence);
    return intervals;
}

}  // namespace rftdem::uq
