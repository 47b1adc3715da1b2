#include "field/random.hpp"

#include <catch2/catch.hpp>

#include <cmath>
#include <vector>

using rftdem::field::RandomStream;

TEST_CASE("RandomStream is reproducible and its streams differ", "[field][random]") {
    RandomStream a(7, 3, 1), b(7, 3, 1), swapped(7, 1, 3), other_seed(8, 3, 1);
    int equal_swapped = 0, equal_seed = 0;
    for (int i = 0; i < 1000; ++i) {
        const auto va = a.next_u64();
        REQUIRE(va == b.next_u64());
        equal_swapped += va == swapped.next_u64();
        equal_seed += va == other_seed.next_u64();
    }
    // Two independent 64-bit streams coincide with probability 1000 * 2^-64: never.
    CHECK(equal_swapped == 0);
    CHECK(equal_seed == 0);
}

TEST_CASE("uniform() lies in (0,1) with mean 1/2 and variance 1/12", "[field][random]") {
    RandomStream s(1, 2);
    const int n = 1'000'000;
    double sum = 0, sq = 0, lo = 1, hi = 0;
    for (int i = 0; i < n; ++i) {
        const double u = s.uniform();
        sum += u, sq += u * u, lo = std::min(lo, u), hi = std::max(hi, u);
    }
    const double mean = sum / n, var = sq / n - mean * mean;
    CHECK(lo > 0.0);
    CHECK(hi < 1.0);
    // sd of the mean = sqrt(1/12 / n) = 2.9e-4: 5 sd.
    CHECK(std::abs(mean - 0.5) < 5 * 2.9e-4);
    // sd of the sample variance = sqrt((1/80 - 1/144) / n) = 7.5e-5: 5 sd.
    CHECK(std::abs(var - 1.0 / 12) < 5 * 7.5e-5);
}

TEST_CASE("normal() has the moments and tail of N(0,1) and streams are uncorrelated",
          "[field][random]") {
    RandomStream s(11, 0), t(11, 1);
    const int n = 1'000'000;
    std::vector<double> z(n), w(n);
    s.fill_normal(z);
    t.fill_normal(w);
    double sum = 0, sq = 0, cross = 0;
    int beyond2 = 0;
    for (int i = 0; i < n; ++i) {
        sum += z[i], sq += z[i] * z[i], cross += z[i] * w[i];
        beyond2 += z[i] > 2.0;
    }
    const double mean = sum / n, var = sq / n - mean * mean;
    CHECK(std::abs(mean) < 5 * 1e-3);                   // sd of the mean = 1/sqrt(n) = 1e-3
    CHECK(std::abs(var - 1) < 5 * 1.414e-3);            // sd of the variance = sqrt(2/n)
    CHECK(std::abs(cross / n) < 5 * 1e-3);              // sd of the cross moment = 1/sqrt(n)
    const double p = static_cast<double>(beyond2) / n;  // P(Z > 2) = 0.0227501
    CHECK(std::abs(p - 0.0227501) < 5 * std::sqrt(0.0227501 * (1 - 0.0227501) / n));
}
