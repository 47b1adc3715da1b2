#include "field/lognormal.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>

namespace rftdem::field {
namespace {
void check_cov(double cov) {
    if (!(std::isfinite(cov) && cov >= 0))
        throw std::invalid_argument("lognormal: cov = " + std::to_string(cov) +
                                    " must be >= 0 and finite");
}
void check_sizes(std::size_t in, std::size_t out, const char* what) {
    if (in != out)
        throw std::invalid_argument(std::string(what) + ": input size " + std::to_string(in) +
                                    " != output size " + std::to_string(out));
}
}  // namespace

double LognormalParams::sigma_ln() const {
    check_cov(cov);
    return std::sqrt(std::log1p(cov * cov));
}
double LognormalParams::mu_ln() const {
    if (!(mean > 0))
        throw std::invalid_argument("lognormal: mean = " + std::to_string(mean) + " must be > 0");
    const double s = sigma_ln();
    return std::log(mean) - 0.5 * s * s;
}

void to_coefficient(double cov, std::span<const double> standard_normal,
                    std::span<double> coefficient_out) {
    check_cov(cov);
    check_sizes(standard_normal.size(), coefficient_out.size(), "to_coefficient");
    if (cov == 0) {
        std::fill(coefficient_out.begin(), coefficient_out.end(), 1.0);
        return;
    }
    const double sigma = std::sqrt(std::log1p(cov * cov));
    const double shift = -0.5 * sigma * sigma;
    for (std::size_t i = 0; i < standard_normal.size(); ++i)
        coefficient_out[i] = std::exp(shift + sigma * standard_normal[i]);
}

void to_lognormal(const LognormalParams& params, std::span<const double> standard_normal,
                  std::span<double> values_out) {
    if (!(params.mean > 0))
        throw std::invalid_argument("lognormal: mean = " + std::to_string(params.mean) +
                                    " must be > 0");
    to_coefficient(params.cov, standard_normal, values_out);
    for (double& v : values_out) v *= params.mean;
}

BondAveraging parse_bond_averaging(std::string_view name) {
    if (name == "arithmetic") return BondAveraging::arithmetic;
    if (name == "harmonic") return BondAveraging::harmonic;
    if (name == "minimum") return BondAveraging::minimum;
    throw std::invalid_argument("unknown bond averaging '" + std::string(name) +
                                "' (known: arithmetic, harmonic, minimum)");
}

void bond_coefficients(std::span<const double> ball_coefficient, std::span<const int> bond_a,
                       std::span<const int> bond_b, BondAveraging averaging,
                       std::span<double> out) {
    check_sizes(bond_a.size(), bond_b.size(), "bond_coefficients (bond_a vs bond_b)");
    check_sizes(bond_a.size(), out.size(), "bond_coefficients");
    const auto n = static_cast<long long>(ball_coefficient.size());
    for (std::size_t k = 0; k < out.size(); ++k) {
        const int a = bond_a[k], b = bond_b[k];
        if (a < 0 || b < 0 || a >= n || b >= n)
            throw std::out_of_range("bond_coefficients: bond " + std::to_string(k) +
                                    " names ball " + std::to_string(a < 0 || a >= n ? a : b) +
                                    " of " + std::to_string(n));
        const double ca = ball_coefficient[a], cb = ball_coefficient[b];
        switch (averaging) {
            case BondAveraging::arithmetic:
                out[k] = 0.5 * (ca + cb);
                break;
            case BondAveraging::harmonic:
                out[k] = 2.0 * ca * cb / (ca + cb);
                break;
            case BondAveraging::minimum:
                out[k] = std::min(ca, cb);
                break;
        }
    }
}

int bound_friction_angles(std::span<double> phi_rad, double max_rad) {
    if (!(max_rad > 0 && max_rad < 0.5 * std::numbers::pi))
        throw std::invalid_argument("bound_friction_angles: max_rad = " + std::to_string(max_rad) +
                                    " must lie in (0, pi/2)");
    int bounded = 0;
    for (double& phi : phi_rad) {
        if (!(phi <= max_rad)) {  // also catches NaN
            phi = max_rad;
            ++bounded;
        }
    }
    return bounded;
}

FieldStatistics field_statistics(std::span<const double> coefficient) {
    FieldStatistics s;
    if (coefficient.empty()) return s;
    const auto n = static_cast<double>(coefficient.size());
    double sum = 0;
    s.min = coefficient[0];
    s.max = coefficient[0];
    for (double c : coefficient) {
        sum += c;
        s.min = std::min(s.min, c);
        s.max = std::max(s.max, c);
        if (c <= 1.0) ++s.weak_count;
    }
    s.mean = sum / n;
    double sq = 0;
    for (double c : coefficient) sq += (c - s.mean) * (c - s.mean);
    const double variance = coefficient.size() > 1 ? sq / (n - 1) : 0.0;
    s.cov = s.mean != 0 ? std::sqrt(variance) / s.mean : 0.0;
    s.weak_fraction = static_cast<double>(s.weak_count) / n;
    return s;
}

}  // namespace rftdem::field
