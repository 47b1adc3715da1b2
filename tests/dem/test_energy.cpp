// Verification 5, energy half: an undamped bonded cluster conserves energy
// over 1e5 steps; a damped one conserves it once the damping loss is counted.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <memory>
#include <random>

#include "dem/linear_contact.hpp"
#include "dem/parallel_bond.hpp"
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

TEST_CASE("the strain energy is each bond's and its overlapping pair's contact's",
          "[dem][energy]") {
    // Scene::strain_energy sums, bond by bond, F_n^2/(2 k_n) + |F_s|^2/(2 k_s) + M_t^2/(2 k_t) +
    // |M_b|^2/(2 k_b) (docs/model.md 2), and for a pair that overlaps by delta its linear
    // contact's k_c delta^2 / 2 + |F_cs|^2 / (2 k_cs). A chain of pairs bonded with a small
    // overlap, each sheared, bent and twisted for a few hundred steps (undamped, so nothing
    // settles), gives every term. Each pair starts where its bond's tension balances its
    // contact's compression (a 0.2 % overlap), so it swings about that and stays in contact. The
    // contact and the bond see the same shear increments from the moment they form (the
    // contact touches throughout and does not slide), so the contact's shear force is the
    // bond's times k_cs / k_s: the reference needs only the bond states. 130 pairs: more than
    // one block of the law's batch.
    ContactSettings cs;
    cs.local_damping = 0;
    Scene s(cs);
    const double r = 3.5e-5;
    const int pairs = 130;
    std::mt19937_64 rng(11);
    std::uniform_real_distribution<double> u(-1, 1);
    const BondSpec spec;
    for (int k = 0; k < pairs; ++k) {
        const double ra = r * (1 + 0.05 * u(rng)), x = k * 10 * r;
        const double overlap = 0.002 * (ra + r), distance = ra + r - overlap;
        const double kn =
            ParallelBond::make(ra, r, distance, spec.modulus_pa, spec.stiffness_ratio,
                               spec.radius_multiplier, spec.moment_factor, spec.tensile_strength_pa,
                               spec.cohesion_pa, spec.friction_angle_rad)
                .normal_stiffness_n_per_m;
        const double kc = LinearContact::ball_ball(cs.ball_modulus_pa, cs.ball_stiffness_ratio,
                                                   cs.friction_coefficient, ra, r)
                              .normal_stiffness_n_per_m;
        const int a = s.add_ball({x, 0, 0}, ra, 2650);
        const int b = s.add_ball({x + distance - kc * overlap / kn, 0, 0}, r, 2650);
        s.add_bond(a, b, spec);  // its rest distance: kn (d - d0) = kc overlap at d
        s.position[b].x = x + distance;
        s.velocity[b] = {1e-4 * u(rng), 1e-2 * u(rng), 1e-2 * u(rng)};
        s.spin[b] = {3e3 * u(rng), 3e3 * u(rng), 3e3 * u(rng)};
    }
    s.set_time_step_safety(0.3);
    s.run(300);
    // the terms summed over the pairs: the bond's normal, shear, twist and bending, the
    // contact's normal and shear
    double term[6] = {};
    for (int k = 0; k < pairs; ++k) {
        const BondState st = s.bond_state(k);
        const BondConstants c = s.bond_params(k);
        term[0] += 0.5 * st.normal_force_n * st.normal_force_n / c.normal_stiffness_n_per_m;
        term[1] += 0.5 * norm2(st.shear_force) / c.shear_stiffness_n_per_m;
        term[2] += 0.5 * st.twist_moment_nm * st.twist_moment_nm / c.twist_stiffness_nm_per_rad;
        term[3] += 0.5 * norm2(st.bending_moment) / c.bending_stiffness_nm_per_rad;
        const int a = s.bond_ball_a(k), b = s.bond_ball_b(k);
        const double overlap = s.radius[a] + s.radius[b] - norm(s.position[b] - s.position[a]);
        // touching now; a separation on the way would have reset the contact's shear force,
        // which the comparison below would show
        REQUIRE(overlap > 0);
        const auto p = LinearContact::ball_ball(cs.ball_modulus_pa, cs.ball_stiffness_ratio,
                                                cs.friction_coefficient, s.radius[a], s.radius[b]);
        const double fcs2 = norm2(st.shear_force) *
                            std::pow(p.shear_stiffness_n_per_m / c.shear_stiffness_n_per_m, 2);
        REQUIRE(std::sqrt(fcs2) < p.friction_coefficient * p.normal_stiffness_n_per_m * overlap);
        term[4] += 0.5 * p.normal_stiffness_n_per_m * overlap * overlap;
        term[5] += 0.5 * fcs2 / p.shear_stiffness_n_per_m;
    }
    double total = 0;
    for (double t : term) total += t;
    // Each term is positive, so the sum's relative rounding is that of one term, a few ulp; the
    // contact's shear force follows the bond's to the rounding of 300 increments: 1e-10. Every
    // term is present far above that (the motions' terms are ~1e-5 of the pre-stress's), so a
    // term left out or miscounted shows.
    for (double t : term) REQUIRE(t > 1e-7 * total);
    CHECK(s.strain_energy() == Approx(total).epsilon(1e-10));
}
