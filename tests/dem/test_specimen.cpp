// docs/model.md 1.2-1.3: bonding and carving, checked against brute force.
#include <catch2/catch.hpp>

#include <cmath>
#include <random>
#include <set>
#include <utility>

#include "dem/specimen.hpp"

using namespace rftdem::dem;

namespace {
Packing random_cloud(int n, double side) {
    Packing p;
    p.params.side_m = side;
    p.cell_side_m = side;
    std::mt19937_64 rng(11);
    std::uniform_real_distribution<double> u(0, side), r(3e-5, 4e-5);
    for (int i = 0; i < n; ++i) {
        p.x.push_back(u(rng));
        p.y.push_back(u(rng));
        p.z.push_back(u(rng));
        p.radius.push_back(r(rng));
    }
    return p;
}
}  // namespace

TEST_CASE("carve keeps the balls within d/2 and bonds every close pair", "[dem][specimen]") {
    const Packing p = random_cloud(3000, 1e-3);
    const double d = 0.8e-3, gap = 0.05;
    const Specimen s = carve(p, d, gap);
    REQUIRE(s.ball_count() > 100);
    std::size_t inside = 0;
    for (std::size_t i = 0; i < p.x.size(); ++i) {
        const double dx = p.x[i] - 0.5e-3, dy = p.y[i] - 0.5e-3, dz = p.z[i] - 0.5e-3;
        if (dx * dx + dy * dy + dz * dz <= 0.25 * d * d) ++inside;
    }
    CHECK(s.ball_count() == inside);
    for (std::size_t i = 0; i < s.ball_count(); ++i) {
        const int m = s.mother_index[i];
        CHECK(s.x[i] == p.x[m] - 0.5e-3);
        CHECK(s.radius[i] == p.radius[m]);
    }
    // brute force: every pair with centre distance < (1 + gap)(R_A + R_B) is bonded, no other
    std::set<std::pair<int, int>> expected, got;
    const int n = static_cast<int>(s.ball_count());
    for (int i = 0; i < n; ++i)
        for (int j = i + 1; j < n; ++j) {
            const double dx = s.x[j] - s.x[i], dy = s.y[j] - s.y[i], dz = s.z[j] - s.z[i];
            const double reach = (1 + gap) * (s.radius[i] + s.radius[j]);
            if (dx * dx + dy * dy + dz * dz < reach * reach) expected.insert({i, j});
        }
    for (std::size_t k = 0; k < s.bond_count(); ++k) got.insert({s.bond_a[k], s.bond_b[k]});
    CHECK(got.size() == s.bond_count());  // no duplicates
    CHECK(got == expected);
    REQUIRE(!expected.empty());
}

TEST_CASE("carve refuses a particle larger than the cube and a negative gap", "[dem][specimen]") {
    const Packing p = random_cloud(100, 1e-3);
    CHECK_THROWS_AS(carve(p, 1.2e-3, 0.05), std::invalid_argument);
    CHECK_THROWS_AS(carve(p, 0.5e-3, -0.1), std::invalid_argument);
}
