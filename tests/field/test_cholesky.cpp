#include "field/kernel.hpp"
#include "field/points.hpp"
#include "field/sampler.hpp"
#include "support.hpp"

#include <catch2/catch.hpp>

#include <cmath>

using namespace rftdem::field;

namespace {
SamplerSettings cholesky_settings() {
    SamplerSettings s;
    s.method = "cholesky";
    s.error_columns = 100000;  // every column: the errors below are exact, not sampled
    return s;
}
}  // namespace

TEST_CASE("dense Cholesky reproduces rho up to its reported jitter", "[field][cholesky]") {
    const PointSet p = uniform_cube_points(400, 2e-3, 1);
    for (double sof : {3e-4, 1e-3, 5e-3}) {
        const auto sampler = make_sampler(p, isotropic("gaussian", sof), cholesky_settings());
        const SamplerReport& r = sampler->report();
        INFO(r.summary());
        CHECK(r.method == "cholesky");
        CHECK(r.reason.find("dense") != std::string::npos);
        // Realized covariance = rho + jitter I exactly; rounding of an n = 400 factor < 1e-12.
        CHECK(r.max_pointwise_variance_error <= r.jitter + 1e-12);
        CHECK(r.max_correlation_error <= 1e-12 + r.jitter);
        CHECK(r.variance_points == 400);
        if (sof == 5e-3) CHECK(r.jitter > 0);  // numerically singular at large SOF (BASELINES.md)
        if (sof == 3e-4) CHECK(r.jitter == 0);
    }
}

TEST_CASE("sparse Cholesky is chosen at small SOF and its error is bounded by the drop tolerance",
          "[field][cholesky]") {
    const PointSet p = uniform_cube_points(2000, 2e-3, 2);
    const auto sampler = make_sampler(p, isotropic("gaussian", 5e-5), cholesky_settings());
    const SamplerReport& r = sampler->report();
    INFO(r.summary());
    CHECK(r.reason.find("sparse") != std::string::npos);
    CHECK(r.memory_bytes < 2000u * 2000u * sizeof(double) / 10);
    // Entries with |rho| < 1e-10 are dropped; nothing else is approximated.
    CHECK(r.max_correlation_error < 1e-10 + r.jitter);
    CHECK(r.max_pointwise_variance_error < 1e-12 + r.jitter);
}

TEST_CASE("Cholesky fields follow rho(distance) for each kernel, isotropic and anisotropic",
          "[field][cholesky]") {
    const PointSet p = uniform_cube_points(300, 2e-3, 3);
    const int realizations = 4000;
    const std::vector<KernelSpec> specs{isotropic("gaussian", 6e-4),
                                        KernelSpec{"gaussian", {1.2e-3, 6e-4, 3e-4}},
                                        isotropic("exponential", 8e-4),
                                        KernelSpec{"exponential", {1.2e-3, 8e-4, 4e-4}},
                                        isotropic("triangular", 1e-3),
                                        KernelSpec{"triangular", {1.5e-3, 1e-3, 6e-4}},
                                        KernelSpec{"triangular_separable", {1.5e-3, 1e-3, 6e-4}}};
    for (const KernelSpec& spec : specs) {
        const auto kernel = make_kernel(spec);
        const auto sampler = make_sampler(p, spec, cholesky_settings());
        INFO(spec.name << " " << spec.sof_m[0] << " " << spec.sof_m[2] << ": "
                       << sampler->report().summary());
        const auto m = test::empirical_moments(*sampler, p, *kernel, realizations, 99);
        // Per point: sd of the sample mean = 1/sqrt(R) = 0.016, of the sample variance
        // sqrt(2/R) = 0.022; the worst of 300 points stays below 4.5 sd (two-sided p ~ 7e-6 each).
        CHECK(m.max_abs_mean < 4.5 / std::sqrt(realizations));
        CHECK(m.max_var_dev <
              4.5 * std::sqrt(2.0 / realizations) + sampler->report().max_pointwise_variance_error);
        // A bin's mean empirical correlation: each pair's estimate has sd <= sqrt((1 + rho^2)/R)
        // <= 0.022; averaging correlated pairs cannot increase it, so 4 sd = 0.09 bounds
        // sampling, plus the method's own reported covariance error.
        CHECK(m.bins_used >= 6);
        CHECK(m.max_bin_dev <
              4 * std::sqrt(2.0 / realizations) + sampler->report().max_correlation_error);
    }
}

TEST_CASE("extreme SOF: nearly independent and nearly constant fields", "[field][cholesky]") {
    const PointSet p = uniform_cube_points(500, 2e-3, 4);
    const int realizations = 2000;
    for (double sof : {5e-5, 5e-3}) {
        const auto spec = isotropic("gaussian", sof);
        const auto sampler = make_sampler(p, spec, cholesky_settings());
        std::vector<double> f(p.size());
        double cross_far = 0, sq0 = 0;
        bool finite = true;
        // Points 0 and 1 are a random pair in the cube: a fixed distance d.
        const double dx = p.x[0] - p.x[1], dy = p.y[0] - p.y[1], dz = p.z[0] - p.z[1];
        const double rho = make_kernel(spec)->correlation(dx, dy, dz);
        for (int r = 0; r < realizations; ++r) {
            sampler->draw(5, r, 0, f);
            for (double v : f) finite = finite && std::isfinite(v);
            cross_far += f[0] * f[1], sq0 += f[0] * f[0];
        }
        INFO("sof " << sof << " rho " << rho << " " << sampler->report().summary());
        CHECK(finite);
        // Sample correlation of one pair: sd <= sqrt((1 + rho^2) / R) <= 0.032; 4.5 sd.
        CHECK(std::abs(cross_far / realizations - rho) <
              4.5 * std::sqrt((1 + rho * rho) / realizations));
        CHECK(std::abs(sq0 / realizations - 1) < 4.5 * std::sqrt(2.0 / realizations));
    }
}
