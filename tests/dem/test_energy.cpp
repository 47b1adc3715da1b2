// Verification 5, energy half: an undamped bonded cluster conserves energy
// over 1e5 steps; a damped one conserves it once the damping loss is counted.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <memory>
#include <random>

#include "dem/scene.hpp"

using namespace rftdem::dem;

namespace {
// A 3 x 3 x 3 bonded cluster with 1 % gaps (only the bonds act), two ball sizes, random
// velocities and spins: energy moves between kinetic and strain at many frequencies. Time step
// 0.3 of the critical estimate.
std::unique_ptr<Scene> bonded_cluster(double local_damping) {
    ContactSettings cs;
    cs.local_damping = local_damping;
    auto scene = std::make_unique<Scene>(cs);
    Scene& s = *scene;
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
    return scene;
}
}  // namespace

TEST_CASE("undamped bonded cluster conserves energy over 1e5 steps", "[dem][energy]") {
    const auto scene = bonded_cluster(0);
    Scene& s = *scene;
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

TEST_CASE("with local damping, kinetic + strain energy + damping loss is conserved",
          "[dem][energy]") {
    // docs/model.md 3: the damping force -beta |F_i| sign(v_i) removes beta |F_i v_i| per unit
    // time; the step sums it (Scene::damping_dissipation), and the crush's instability check
    // counts it in the balance E_k + E_s + D = E_0 (no plates, no friction, no breakage here).
    const auto scene = bonded_cluster(0.5);
    Scene& s = *scene;
    s.track_damping_dissipation(true);
    const double e0 = s.kinetic_energy() + s.strain_energy();
    double worst = 0;
    for (int i = 0; i < 200; ++i) {
        s.run(100);
        const double held = s.kinetic_energy() + s.strain_energy();
        worst = std::max(worst, std::abs(held + s.damping_dissipation() - e0) / e0);
    }
    REQUIRE(s.intact_bond_count() == s.bond_count());
    // the damping has removed nearly all of the energy: the balance is not trivially E_0 = E_0
    CHECK(s.damping_dissipation() > 0.9 * e0);
    // The loss is summed as the damping force times the displacement it acts over, the
    // discrete work of the scheme; what remains is velocity Verlet's own bounded energy error,
    // O((omega dt)^2) ~ 1e-3 at this safety factor, as in the undamped case (measured: 5e-4).
    // An unstable step's spurious energy is a multiple of E_0.
    CHECK(worst < 5e-3);
    // The instability check's count of the loss (beta |F| |v(t+dt/2)| dt) stays close to it
    // in this stable run (measured: 3.9 % of E_0 above): far inside the 50 % margin of the
    // crush's energy budget, so it raises no false alarm.
    CHECK(s.damping_activity() >= s.damping_dissipation());
    CHECK(s.damping_activity() - s.damping_dissipation() < 0.06 * e0);
}
