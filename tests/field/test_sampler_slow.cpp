// Slow: auto's fields at n above the dense limit follow rho(distance) (label slow).
#include "field/sampler.hpp"
#include "support.hpp"

#include <catch2/catch.hpp>

#include <cmath>

using namespace rftdem::field;

TEST_CASE("auto fields follow rho(distance), isotropic and anisotropic, at n above the dense limit",
          "[field][sampler]") {
    const PointSet p = uniform_cube_points(4500, 2e-3, 56);
    const int realizations = 1000;
    for (const KernelSpec& spec :
         {isotropic("gaussian", 4e-4), KernelSpec{"gaussian", {1e-3, 5e-4, 2.5e-4}},
          isotropic("exponential", 2e-4)}) {
        const auto kernel = make_kernel(spec);
        const auto sampler = make_sampler(p, spec, SamplerSettings{});
        INFO(sampler->report().summary());
        const auto m = test::empirical_moments(*sampler, p, *kernel, realizations, 77, 15);
        // Every 15th point (300) for pairs. Per-point variance: sd sqrt(2/R) = 0.045; worst of
        // 4500 points < 5 sd, plus the method's reported variance error.
        CHECK(m.max_var_dev <
              5 * std::sqrt(2.0 / realizations) + sampler->report().max_pointwise_variance_error);
        // Bin means: one pair's sd <= sqrt(2/R) = 0.045, 4 sd, plus the reported correlation error.
        CHECK(m.bins_used >= 5);
        CHECK(m.max_bin_dev <
              4 * std::sqrt(2.0 / realizations) + sampler->report().max_correlation_error);
    }
}

TEST_CASE("auto meets the targets at n = 28,844 for every SOF of the studies",
          "[field][sampler][slow]") {
    // The main use: the whole 2 mm mother cube (uniform points of the packing's count).
    // Accuracy only: time and memory are the benchmark's business (bench/field).
    const PointSet p = uniform_cube_points(28844, 2e-3, 57);
    // 1.5e-4 and 2e-4: the band where vecchia misses the 1 % worst point and kl_tensor needs
    // 20,000 to 55,000 modes.
    for (double sof : {5e-5, 1e-4, 1.5e-4, 2e-4, 3e-4, 5e-4, 1e-3, 5e-3}) {
        const auto sampler = make_sampler(p, isotropic("gaussian", sof), SamplerSettings{});
        const SamplerReport& r = sampler->report();
        INFO(r.summary());
        test::check_auto_targets(r);
        CHECK(r.memory_bytes < (std::size_t{1} << 30));
    }
}
