// make_sampler: auto, reproducibility, loud errors, lognormal coefficients on a field.
#include "field/lognormal.hpp"
#include "field/sampler.hpp"
#include "support.hpp"

#include <catch2/catch.hpp>

#include <cmath>
#include <thread>

using namespace rftdem::field;

TEST_CASE("a field depends on (seed, realization, property) only, whatever the thread",
          "[field][sampler]") {
    const PointSet p = uniform_cube_points(500, 2e-3, 51);
    const auto sampler = make_sampler(p, isotropic("gaussian", 5e-4), SamplerSettings{});
    std::vector<double> a(500), b(500), c(500), d(500);
    sampler->draw(7, 3, 0, a);
    sampler->draw(7, 3, 0, b);
    CHECK(a == b);
    sampler->draw(7, 4, 0, c);
    sampler->draw(7, 3, 1, d);
    CHECK(a != c);
    CHECK(a != d);
    // Concurrent draws from two threads give the serial values.
    std::vector<std::vector<double>> threaded(8, std::vector<double>(500));
    std::thread t1([&] {
        for (int r = 0; r < 8; r += 2) sampler->draw(7, r, 0, threaded[r]);
    });
    std::thread t2([&] {
        for (int r = 1; r < 8; r += 2) sampler->draw(7, r, 0, threaded[r]);
    });
    t1.join();
    t2.join();
    CHECK(threaded[3] == a);
    std::vector<double> wrong(499);
    CHECK_THROWS_AS(sampler->draw(7, 3, 0, wrong), std::invalid_argument);
}

TEST_CASE("make_sampler fails loudly on bad input", "[field][sampler]") {
    const PointSet p = uniform_cube_points(50, 2e-3, 52);
    SamplerSettings s;
    s.method = "fft";
    CHECK_THROWS_WITH(
        make_sampler(p, KernelSpec{}, s),
        Catch::Contains("fft") && Catch::Contains("auto, cholesky, kl, kl_tensor, vecchia"));
    CHECK_THROWS_AS(make_sampler(PointSet{}, KernelSpec{}, SamplerSettings{}),
                    std::invalid_argument);
    SamplerSettings bad;
    bad.variance_error = 0;
    CHECK_THROWS_AS(make_sampler(p, KernelSpec{}, bad), std::invalid_argument);
    SamplerSettings bad_corr;
    bad_corr.correlation_error = 0;
    CHECK_THROWS_AS(make_sampler(p, KernelSpec{}, bad_corr), std::invalid_argument);
    CHECK_THROWS_WITH(make_sampler(p, isotropic("gaussian", -1e-3), SamplerSettings{}),
                      Catch::Contains("sof"));
}

TEST_CASE("auto: exact Cholesky for small n, cheaper methods with measured errors for large n",
          "[field][sampler]") {
    {
        const auto sampler =
            make_sampler(uniform_cube_points(1000, 2e-3, 53), KernelSpec{}, SamplerSettings{});
        CHECK(sampler->report().method == "cholesky");
        CHECK(sampler->report().reason.find("auto") != std::string::npos);
    }
    const PointSet p = uniform_cube_points(5000, 2e-3, 54);
    for (double sof : {5e-5, 5e-4, 5e-3}) {
        const auto sampler = make_sampler(p, isotropic("gaussian", sof), SamplerSettings{});
        const SamplerReport& r = sampler->report();
        INFO(r.summary());
        test::check_auto_targets(r);
        // The separable KL compresses at large SOF, the conditional sampler at small SOF.
        CHECK(r.method == (sof < 1e-4 ? "vecchia" : "kl_tensor"));
        std::vector<double> f(p.size());
        sampler->draw(1, 0, 0, f);
        for (double v : f) REQUIRE(std::isfinite(v));
    }
    // A non-separable kernel takes the conditional sampler.
    const auto exp_sampler = make_sampler(p, isotropic("exponential", 3e-4), SamplerSettings{});
    INFO(exp_sampler->report().summary());
    CHECK(exp_sampler->report().method == "vecchia");
}

TEST_CASE("coefficients over realizations: mean 1, target COV, normal ln-values, right tails",
          "[field][sampler]") {
    const PointSet p = uniform_cube_points(400, 2e-3, 55);
    const auto sampler = make_sampler(p, isotropic("gaussian", 1e-3), SamplerSettings{});
    const int realizations = 4000;
    const std::size_t probes[] = {0, 100, 200, 300, 399};
    for (double cov : {0.3, 1.0}) {
        const double sigma = std::sqrt(std::log1p(cov * cov));
        std::vector<double> z(p.size()), c(p.size());
        std::vector<std::vector<double>> at(5);
        for (int r = 0; r < realizations; ++r) {
            sampler->draw(11, r, 0, z);
            to_coefficient(cov, z, c);
            for (int k = 0; k < 5; ++k) at[k].push_back(c[probes[k]]);
        }
        for (int k = 0; k < 5; ++k) {
            const FieldStatistics s = field_statistics(at[k]);
            INFO("cov " << cov << " point " << probes[k] << " mean " << s.mean << " cov " << s.cov);
            // sd of the sample mean = cov / sqrt(R) (0.0047 / 0.016); 5 sd.
            CHECK(std::abs(s.mean - 1) < 5 * cov / std::sqrt(realizations));
            // sd of the sample COV ~ cov sqrt((kurtosis - 1) / 4R): 0.0045 at COV 0.3
            // (kurtosis 4.6); at COV 1 the kurtosis is 114, sd ~ 0.085: 5 sd each.
            CHECK(std::abs(s.cov - cov) < (cov < 0.5 ? 5 * 0.0045 : 5 * 0.085));
            // ln c ~ N(-sigma^2/2, sigma^2): the fractions below mu + z sigma match Phi(z);
            // binomial sd sqrt(p(1-p)/R) <= 0.0079; 5 sd.
            const double mu = -0.5 * sigma * sigma;
            const double zs[] = {-2, -1, 0, 1, 2};
            const double phi[] = {0.0227501, 0.1586553, 0.5, 0.8413447, 0.9772499};
            for (int q = 0; q < 5; ++q) {
                double below = 0;
                for (double v : at[k]) below += std::log(v) < mu + zs[q] * sigma;
                below /= realizations;
                CHECK(std::abs(below - phi[q]) <
                      5 * std::sqrt(phi[q] * (1 - phi[q]) / realizations));
            }
        }
    }
}
