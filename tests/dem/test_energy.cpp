// Verification 5, energy half: an undamped bonded cluster conserves energy
// over 1e5 steps.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <random>

#include "dem/scene.hpp"

using namespace rftdem::dem;

TEST_CASE("undamped bonded cluster conserves energy over 1e5 steps", "[dem][energy]") {
    ContactSettings cs;
    cs.local_damping = 0;
    Scene s(cs);
    const double r = 3.5e-5, spacing = 2.02 * r;  // 1 % gaps: only the bonds act
    const int m = 3;
    auto id = [&](int i, int j, int k) { return (k * m + j) * m + i; };
    for (int k = 0; k < m; ++k)
        for (int j = 0; j < m; ++j)
            for (int i = 0; i < m; ++i)
                s.add_ball({i * spacing, j * spacing, k * spacing},
                           r * (1 - 0.1 * ((i + j + k) % 2)), 2650);
    for (int k = 0; k < m; ++k)
        for (int j = 0; j < m; ++j)
            for (int i = 0; i < m; ++i) {
                if (i + 1 < m) s.add_bond(id(i, j, k), id(i + 1, j, k), {});
                if (j + 1 < m) s.add_bond(id(i, j, k), id(i, j + 1, k), {});
                if (k + 1 < m) s.add_bond(id(i, j, k), id(i, j, k + 1), {});
            }
    std::mt19937_64 rng(7);
    std::uniform_real_distribution<double> u(-1, 1);
    for (std::size_t i = 0; i < s.ball_count(); ++i) {
        s.velocity[i] = {1e-2 * u(rng), 1e-2 * u(rng), 1e-2 * u(rng)};
        s.spin[i] = {300 * u(rng), 300 * u(rng), 300 * u(rng)};
    }
    s.set_time_step_safety(0.3);
    s.initialize();
    const double e0 = s.kinetic_energy() + s.strain_energy();
    double worst = 0, ke_min = e0, ke_max = 0;
    for (int i = 0; i < 1000; ++i) {
        s.run(100);
        const double ke = s.kinetic_energy();
        worst = std::max(worst, std::abs(ke + s.strain_energy() - e0) / e0);
        ke_min = std::min(ke_min, ke);
        ke_max = std::max(ke_max, ke);
    }
    REQUIRE(s.intact_bond_count() == s.bond_count());
    // the energy really moves between kinetic and strain (the test is not trivial)
    CHECK(ke_max - ke_min > 0.2 * e0);
    // Velocity Verlet is symplectic: the energy error stays bounded at O((omega dt)^2)
    // ~ 1e-3 at this safety factor (0.3 of sqrt(m/K)) with no secular drift; the
    // incremental (rotated) shear update is not exactly conservative, so the bound
    // over 1e5 steps is set at 1 %.
    CHECK(worst < 1e-2);
}
