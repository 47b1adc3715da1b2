// Separable (tensor-product) KL for the Gaussian kernel.
#include "field/sampler_method.hpp"
#include "support.hpp"

#include <catch2/catch.hpp>

#include <cmath>
#include <numeric>

using namespace rftdem::field;

TEST_CASE("kl_tensor with every mode reproduces rho (Nystrom accuracy)", "[field][kl_tensor]") {
    const PointSet p = uniform_cube_points(300, 2e-3, 31);
    for (const KernelSpec& spec :
         {isotropic("gaussian", 8e-4), KernelSpec{"gaussian", {2e-3, 1e-3, 6e-4}}}) {
        const auto kernel = make_kernel(spec);
        SamplerSettings s;
        s.kl_modes = 1'000'000;  // keep every product mode above the 1e-14 floor
        const auto kl = detail::make_method("kl_tensor", p, *kernel, s);
        const Eigen::MatrixXd c = kl->covariance_columns(all_points(p.size()));
        INFO(kl->report().reason);
        // Gauss-Legendre Nystrom on >= 8 nodes per SOF resolves the Gaussian to ~1e-12; the
        // dropped modes (each 1-D share < 1e-13, products < 1e-14) add < 1e-9 in total.
        CHECK((c - exact_matrix(p, *kernel)).cwiseAbs().maxCoeff() < 1e-8);
    }
}

TEST_CASE("kl_tensor meets the targets with the fewest threshold modes and exact errors",
          "[field][kl_tensor]") {
    const PointSet p = uniform_cube_points(800, 2e-3, 32);
    const auto kernel = make_kernel(isotropic("gaussian", 5e-4));
    SamplerSettings s;
    s.error_columns = 800;
    auto kl = detail::make_method("kl_tensor", p, *kernel, s);
    detail::measure_errors(*kl, p, *kernel, s, 800);
    const SamplerReport& r = kl->report();
    INFO(r.summary());
    CHECK(r.mean_variance_error <= s.variance_error);
    CHECK(r.max_pointwise_variance_error <= s.pointwise_variance_error);
    // The variances used to choose the modes are the realized covariance's diagonal.
    const Eigen::MatrixXd c = kl->covariance_columns(all_points(p.size()));
    std::vector<double> v(p.size());
    REQUIRE(kl->variances(v));
    for (std::size_t i = 0; i < p.size(); ++i) REQUIRE(c(i, i) == Approx(v[i]).margin(1e-12));
    // Cauchy-Schwarz on the PSD remainder: |C_ij - rho_ij| <= sqrt(e_i e_j) <= worst e (+ Nystrom
    // 1e-8).
    Eigen::MatrixXd difference = (c - exact_matrix(p, *kernel)).cwiseAbs();
    difference.diagonal()
        .setZero();  // the correlation error is off-diagonal; the diagonal is the variance error
    const double corr = difference.maxCoeff();
    CHECK(corr <= r.max_pointwise_variance_error + 1e-8);
    CHECK(r.max_correlation_error == Approx(corr).margin(1e-12));  // all columns checked
    // A looser target needs fewer modes.
    SamplerSettings loose = s;
    loose.pointwise_variance_error = 0.2;
    loose.variance_error = 0.05;
    CHECK(detail::make_method("kl_tensor", p, *kernel, loose)->report().modes < r.modes);
}

TEST_CASE("kl_tensor: normalised variance, refusals", "[field][kl_tensor]") {
    const PointSet p = uniform_cube_points(500, 2e-3, 33);
    SamplerSettings s;
    s.method = "kl_tensor";
    s.normalize_variance = true;
    s.error_columns = 500;
    const auto sampler = make_sampler(p, isotropic("gaussian", 1e-3), s);
    INFO(sampler->report().summary());
    CHECK(sampler->report().max_pointwise_variance_error < 1e-12);
    // Rescaling by at most 1/sqrt(1 - 0.05) moves correlations by < 0.06 at worst.
    CHECK(sampler->report().max_correlation_error < 0.06);
    CHECK_THROWS_AS(make_sampler(p, isotropic("exponential", 1e-3), s), std::invalid_argument);
    s.normalize_variance = false;
    CHECK_THROWS_WITH(
        make_sampler(uniform_cube_points(5000, 2e-3, 1), isotropic("gaussian", 5e-5), s),
        Catch::Contains("a draw would exceed"));
}
