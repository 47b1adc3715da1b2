#pragma once
// The random field's defaults, stated once: the sampler's settings (field/sampler.hpp) and the
// study file's [field] section (uq/study/study.hpp) both start from these.

namespace rftdem::field::defaults {

// docs/model.md 4: the random field's level of the published study (COV 0.3, SOF 1 mm).
inline constexpr double cov = 0.3;
inline constexpr double sof_m = 1e-3;
inline constexpr const char* kernel = "gaussian";
inline constexpr const char* method = "auto";
// The accuracy targets auto chooses a method by. The worst point is held to 1 %: at the
// mother cube's 28,844 points every SOF from 5e-5 to 5e-3 m meets it within 3.3 s of setup
// and 0.06 s a draw (field/README.md), where a crush costs 5 to 200 s.
inline constexpr double variance_error = 0.01;            // mean over points of |1 - var_i|
inline constexpr double pointwise_variance_error = 0.01;  // worst point
inline constexpr double correlation_error = 0.05;  // worst |C_ij - rho_ij| on the checked columns

}  // namespace rftdem::field::defaults
