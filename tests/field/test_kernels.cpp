#include "field/kernel.hpp"

#include <catch2/catch.hpp>

#include <cmath>
#include <numbers>
#include <stdexcept>

using namespace rftdem::field;

TEST_CASE("Gaussian kernel is docs/model.md's formula with the pi, anisotropic and separable",
          "[field][kernel]") {
    KernelSpec spec{"gaussian", {1e-3, 2e-3, 4e-3}};
    const auto k = make_kernel(spec);
    CHECK(k->correlation(0, 0, 0) == 1.0);
    // rho = exp(-pi [(dx/sx)^2 + (dy/sy)^2 + (dz/sz)^2]); relative rounding of exp ~ 1e-16.
    CHECK(k->correlation(1e-3, 0, 0) == Approx(std::exp(-std::numbers::pi)).epsilon(1e-14));
    CHECK(k->correlation(0, 1e-3, 0) == Approx(std::exp(-std::numbers::pi / 4)).epsilon(1e-14));
    CHECK(k->correlation(0.5e-3, 1e-3, 2e-3) ==
          Approx(std::exp(-std::numbers::pi * 0.75)).epsilon(1e-14));
    REQUIRE(k->separable());
    CHECK(k->correlation_1d(0, 0.3e-3) * k->correlation_1d(1, 0.2e-3) *
              k->correlation_1d(2, 1e-3) ==
          Approx(k->correlation(0.3e-3, 0.2e-3, 1e-3)).epsilon(1e-14));
    // The support radius is where the correlation (along the longest SOF) falls to eps.
    CHECK(k->correlation(0, 0, k->support_radius_m(1e-8)) == Approx(1e-8).epsilon(1e-9));
}

TEST_CASE("exponential and triangular kernels", "[field][kernel]") {
    const auto e = make_kernel(isotropic("exponential", 1e-3));
    CHECK(e->correlation(0.3e-3, 0.4e-3, 0) == Approx(std::exp(-2 * 0.5)).epsilon(1e-14));
    CHECK(e->correlation(0, 0, e->support_radius_m(1e-6)) == Approx(1e-6).epsilon(1e-9));
    CHECK_FALSE(e->separable());
    CHECK_THROWS_AS(e->correlation_1d(0, 1.0), std::logic_error);
    const auto t = make_kernel(isotropic("triangular", 2e-3));
    CHECK(t->correlation(0.6e-3, 0.8e-3, 0) == Approx(0.5).epsilon(1e-14));
    CHECK(t->correlation(2.1e-3, 0, 0) == 0.0);
    CHECK(t->support_radius_m(1e-12) == 2e-3);
    const auto ts = make_kernel(KernelSpec{"triangular_separable", {1e-3, 2e-3, 4e-3}});
    REQUIRE(ts->separable());
    CHECK(ts->correlation(0.5e-3, 1e-3, 1e-3) == Approx(0.5 * 0.5 * 0.75).epsilon(1e-14));
    CHECK(ts->correlation(1.1e-3, 0, 0) == 0.0);
}

TEST_CASE("make_kernel rejects unknown names and bad SOF loudly", "[field][kernel]") {
    CHECK(kernel_names() == std::vector<std::string>{"gaussian", "exponential", "triangular",
                                                     "triangular_separable"});
    try {
        make_kernel(isotropic("matern", 1e-3));
        FAIL("no exception");
    } catch (const std::invalid_argument& error) {
        const std::string message = error.what();
        CHECK(message.find("matern") != std::string::npos);
        CHECK(message.find("gaussian, exponential, triangular, triangular_separable") !=
              std::string::npos);
    }
    CHECK_THROWS_AS(make_kernel(KernelSpec{"gaussian", {1e-3, -1e-3, 1e-3}}),
                    std::invalid_argument);
    CHECK_THROWS_AS(make_kernel(KernelSpec{"gaussian", {1e-3, 1e-3, NAN}}), std::invalid_argument);
}
