// Vecchia nearest-neighbour conditional sampler.
#include "field/sampler_method.hpp"
#include "support.hpp"

#include <catch2/catch.hpp>

#include <cmath>
#include <numeric>

using namespace rftdem::field;

TEST_CASE("vecchia conditioning on all predecessors is exact", "[field][vecchia]") {
    // m >= n - 1: every conditional is the exact one, so L L^T = rho up to the 1e-10 nugget.
    const PointSet p = uniform_cube_points(200, 2e-3, 41);
    const auto kernel = make_kernel(isotropic("gaussian", 3e-4));
    SamplerSettings s;
    s.vecchia_neighbours = 199;
    const auto v = detail::make_method("vecchia", p, *kernel, s);
    const Eigen::MatrixXd c = v->covariance_columns(all_points(p.size()));
    CHECK((c - exact_matrix(p, *kernel)).cwiseAbs().maxCoeff() < 1e-8);
}

TEST_CASE(
    "vecchia is accurate where the SOF is small against the extent and reports measured errors",
    "[field][vecchia]") {
    const PointSet p = uniform_cube_points(1500, 2e-3, 42);
    for (double sof : {5e-5, 1e-4}) {
        const auto kernel = make_kernel(isotropic("gaussian", sof));
        SamplerSettings s;
        s.method = "vecchia";
        s.error_columns = 1500;  // all columns: the report is the exact error
        const auto sampler = make_sampler(p, isotropic("gaussian", sof), s);
        const SamplerReport& r = sampler->report();
        INFO(r.summary());
        CHECK(r.variance_points == 1500);
        // Measured at this density (spacing ~0.17 mm, 40 neighbours): < 1e-5; allow 1e-4.
        CHECK(r.max_correlation_error < 1e-4);
        CHECK(r.max_pointwise_variance_error < 1e-4);
        // Independent check of the report against the exact kernel.
        const auto v = detail::make_method("vecchia", p, *kernel, s);
        const Eigen::MatrixXd c = v->covariance_columns(all_points(p.size()));
        const Eigen::MatrixXd rho = exact_matrix(p, *kernel);
        const double off = (c - rho).cwiseAbs().maxCoeff();
        CHECK(r.max_correlation_error ==
              Approx(off).margin(1e-12 + r.max_pointwise_variance_error));
    }
}

TEST_CASE("vecchia: more neighbours, smaller error at a middle SOF", "[field][vecchia]") {
    const PointSet p = uniform_cube_points(1000, 2e-3, 43);
    const auto kernel = make_kernel(isotropic("exponential", 5e-4));
    double previous = 1;
    for (int m : {10, 40, 120}) {
        SamplerSettings s;
        s.vecchia_neighbours = m;
        auto v = detail::make_method("vecchia", p, *kernel, s);
        detail::measure_errors(*v, p, *kernel, s, 1000);
        INFO(m << ": " << v->report().summary());
        CHECK(v->report().max_correlation_error < previous);
        previous = v->report().max_correlation_error;
    }
    CHECK(previous < 0.01);  // 120 neighbours of 1000 points: a near-exact factor
}
