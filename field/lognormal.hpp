#pragma once
// Lognormal material coefficients, bond values and the friction-angle bound (docs/model.md 4).
#include <cstddef>
#include <span>
#include <string_view>

namespace rftdem::field {

// k = exp(mu_ln + sigma_ln N), sigma_ln = sqrt(ln(1 + cov^2)), mu_ln = ln(mean) - sigma_ln^2/2.
struct LognormalParams {
    double mean = 1;
    double cov = 0.3;
    double sigma_ln() const;
    double mu_ln() const;
};

// coefficient = k / mu_k = exp(sigma_ln N - sigma_ln^2 / 2): lognormal with mean 1 and the
// given COV. cov = 0 gives exactly 1 everywhere (no field); cov < 0 throws.
void to_coefficient(double cov, std::span<const double> standard_normal,
                    std::span<double> coefficient_out);

// property = mean * coefficient (docs/model.md 4: one lognormal per property).
void to_lognormal(const LognormalParams& params, std::span<const double> standard_normal,
                  std::span<double> values_out);

enum class BondAveraging { arithmetic, harmonic, minimum };
// "arithmetic" | "harmonic" | "minimum"; throws std::invalid_argument listing them.
BondAveraging parse_bond_averaging(std::string_view name);

// A bond's coefficient from its two balls' coefficients.
void bond_coefficients(std::span<const double> ball_coefficient, std::span<const int> bond_a,
                       std::span<const int> bond_b, BondAveraging averaging, std::span<double> out);

// The friction-angle bound (docs/model.md 4: phi must stay below 90 deg). Rule: phi is clipped
// to max_rad, phi = min(phi, max_rad), a hard cap that leaves every angle below the cap
// untouched (so the field's distribution is unchanged below it). Returns how many angles
// were clipped. max_rad must lie in (0, pi/2).
inline constexpr double kDefaultMaxFrictionAngleRad = 80.0 * 3.14159265358979323846 / 180.0;
int bound_friction_angles(std::span<double> phi_rad, double max_rad = kDefaultMaxFrictionAngleRad);

struct FieldStatistics {
    double mean = 0, cov = 0, min = 0, max = 0, weak_fraction = 0;
    std::size_t weak_count = 0;  // coefficient <= 1
};
FieldStatistics field_statistics(std::span<const double> coefficient);

}  // namespace rftdem::field
