// Anasazi KL (method kl) against Eigen's dense eigensolver and against Cholesky.
#include "field/sampler_method.hpp"
#include "support.hpp"

#include <catch2/catch.hpp>

#include <Eigen/Eigenvalues>

#include <cmath>
#include <numeric>

using namespace rftdem::field;

TEST_CASE("kl: Anasazi's truncated covariance equals the dense eigendecomposition's",
          "[field][kl]") {
    const PointSet p = uniform_cube_points(500, 2e-3, 21);
    const auto kernel = make_kernel(isotropic("gaussian", 1e-3));
    const Eigen::MatrixXd rho = exact_matrix(p, *kernel);
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> dense(rho);
    const Eigen::VectorXd lambda = dense.eigenvalues().reverse();
    // Choose a truncation with a clear spectral gap, so the truncated subspace is well defined.
    int modes = 15;
    for (int k = 15; k <= 40; ++k)
        if (lambda[k - 1] / lambda[k] > lambda[modes - 1] / lambda[modes]) modes = k;
    SamplerSettings s;
    s.method = "kl";
    s.kl_modes = modes;
    s.error_columns = 500;
    const auto kl = detail::make_method("kl", p, *kernel, s);
    const Eigen::MatrixXd v = dense.eigenvectors().rowwise().reverse().leftCols(modes);
    const Eigen::MatrixXd truncated = v * lambda.head(modes).asDiagonal() * v.transpose();
    const Eigen::MatrixXd realized = kl->covariance_columns(all_points(p.size()));
    INFO("modes " << modes << " gap " << lambda[modes - 1] / lambda[modes]);
    // Anasazi's residual tolerance 1e-9 (relative) bounds each eigenvector's error by
    // ~1e-9 / relative gap (>= 1.1 here): 1e-7 in every covariance entry is generous.
    CHECK((realized - truncated).cwiseAbs().maxCoeff() < 1e-7);
    CHECK(kl->report().captured_variance == Approx(lambda.head(modes).sum() / 500).epsilon(1e-9));
}

TEST_CASE(
    "kl: more modes converge to the Cholesky covariance and the reported errors are the measured "
    "ones",
    "[field][kl]") {
    const PointSet p = uniform_cube_points(400, 2e-3, 22);
    const auto kernel = make_kernel(isotropic("gaussian", 7e-4));
    const Eigen::MatrixXd rho = exact_matrix(p, *kernel);
    double previous = 1e300;
    for (int modes : {10, 40, 160, 400}) {
        SamplerSettings s;
        s.method = "kl";
        s.kl_modes = modes;
        s.error_columns = 400;  // all columns: the report is then the exact error
        auto kl = detail::make_method("kl", p, *kernel, s);
        detail::measure_errors(*kl, p, *kernel, s, s.error_columns);
        const Eigen::MatrixXd c = kl->covariance_columns(all_points(p.size()));
        const double corr = (c - rho).cwiseAbs().maxCoeff();
        const double mean_var = (1.0 - c.diagonal().array()).abs().mean();
        const double worst_var = (1.0 - c.diagonal().array()).abs().maxCoeff();
        INFO(modes << " modes: " << kl->report().summary());
        // The report is computed from the same realized covariance: agreement to rounding.
        CHECK(kl->report().max_pointwise_variance_error == Approx(worst_var).margin(1e-12));
        CHECK(kl->report().mean_variance_error == Approx(mean_var).margin(1e-12));
        CHECK(kl->report().max_correlation_error ==
              Approx(std::max(corr, 0.0)).margin(1e-9 + worst_var));
        // Truncation error only falls as modes are added.
        CHECK(worst_var < previous);
        previous = worst_var;
        if (modes == 400) CHECK(corr < 1e-10);  // all modes: rho itself, to eigensolver rounding
    }
}

TEST_CASE("kl: chooses the fewest modes meeting the targets, or says it does not compress",
          "[field][kl]") {
    const PointSet p = uniform_cube_points(600, 2e-3, 23);
    SamplerSettings s;
    s.method = "kl";
    const auto sampler = make_sampler(p, isotropic("gaussian", 2e-3), s);
    const SamplerReport& r = sampler->report();
    INFO(r.summary());
    CHECK(r.method == "kl");
    CHECK(r.mean_variance_error <= s.variance_error);
    CHECK(r.max_pointwise_variance_error <= s.pointwise_variance_error);
    CHECK(r.modes > 5);
    CHECK(r.modes < 100);
    // Minimal: one mode fewer would miss a target.
    SamplerSettings fewer = s;
    fewer.kl_modes = r.modes - 1;
    const auto smaller = make_sampler(p, isotropic("gaussian", 2e-3), fewer);
    CHECK((smaller->report().mean_variance_error > s.variance_error ||
           smaller->report().max_pointwise_variance_error > s.pointwise_variance_error));
    try {
        make_sampler(uniform_cube_points(300, 2e-3, 24), isotropic("gaussian", 5e-5), s);
        FAIL("no exception");
    } catch (const std::runtime_error& e) {
        CHECK(std::string(e.what()).find("does not compress") != std::string::npos);
    }
}

TEST_CASE(
    "kl: rescaling to unit variance removes the pointwise error and reports the correlation error",
    "[field][kl]") {
    const PointSet p = uniform_cube_points(500, 2e-3, 25);
    SamplerSettings s;
    s.method = "kl";
    s.normalize_variance = true;
    s.error_columns = 500;
    const auto sampler = make_sampler(p, isotropic("gaussian", 1e-3), s);
    const SamplerReport& r = sampler->report();
    INFO(r.summary());
    CHECK(r.max_pointwise_variance_error < 1e-12);
    CHECK(r.max_correlation_error > 0);
    CHECK(r.max_correlation_error < 0.1);
}
