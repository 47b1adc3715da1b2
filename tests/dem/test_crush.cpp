// The crushing test harness (docs/model.md 5): plate forces, displacement, strength units.
#include <catch2/catch.hpp>

#include <cmath>
#include <numbers>

#include "dem/crush.hpp"
#include "lattice.hpp"

using namespace rftdem::dem;

TEST_CASE("one ball between the plates: F = (k_wall/2) displacement", "[dem][crush]") {
    Specimen sp;
    const double r = 3.5e-5;
    sp.diameter_m = 2 * r;
    sp.x = {0};
    sp.y = {0};
    sp.z = {0};
    sp.radius = {r};
    sp.mother_index = {0};
    CrushSettings cs;
    cs.plate_velocity_m_per_s = 0.01;
    cs.max_displacement_ratio = 0.01;
    const CrushResult res = crush(sp, Material{}, BondProperties::uniform(0), cs);
    CHECK(res.stop_reason == "displacement limit");
    CHECK_FALSE(res.failed_by_drop);
    // the two ball-wall springs k = pi R E act in series
    const double k = std::numbers::pi * r * 2e9 / 2;
    REQUIRE(res.curve_force_n.size() > 10);
    const std::size_t last = res.curve_force_n.size() - 1;
    // Quasi-static: the inertial lag of the ball is m v / (damped stiffness) ~ 1e-3 of
    // the final displacement (0.7 um); 1 % bounds it.
    CHECK(res.curve_force_n[last] == Approx(k * res.curve_displacement_m[last]).epsilon(1e-2));
    CHECK(res.peak_force_n == Approx(k * cs.max_displacement_ratio * sp.diameter_m).epsilon(1e-2));
    // docs/model.md 5: sigma = F_p [N] / d [mm]^2
    CHECK(res.crushing_strength_mpa ==
          Approx(res.peak_force_n / std::pow(2 * r * 1e3, 2)).epsilon(1e-14));
}

TEST_CASE("a bonded lattice particle fails by a force drop and records its breaks",
          "[dem][crush]") {
    const Specimen sp = carve(testing::cubic_lattice(7, 3.5e-5), 0.45e-3, 0.05);
    CrushSettings cs;
    cs.plate_velocity_m_per_s = 0.5;
    const CrushResult res = crush(sp, Material{}, BondProperties::uniform(sp.bond_count()), cs);
    CHECK(res.failed_by_drop);
    CHECK(res.stop_reason == "force drop");
    const int broken = res.bonds_broken_tension + res.bonds_broken_shear;
    CHECK(broken == static_cast<int>(res.breaks.size()));
    CHECK(broken > 0);
    // the drop criterion: the last force is below half the running maximum
    CHECK(res.curve_force_n.size() <= static_cast<std::size_t>(cs.curve_samples));
    CHECK(res.displacement_at_peak_m > 0);
    CHECK(res.displacement_at_peak_m < cs.max_displacement_ratio * sp.diameter_m);
    // Break positions are bond contact points: within d/2 + R of the centre, plus the edge's
    // outward motion by the time of the break. Squeezed by the plate travel u = v t, the
    // particle widens by at most half its axial strain if it keeps its volume, a third more if
    // it dilates as a failing bonded assembly does: a radius factor 1 + (2/3) u/d. (Measured:
    // 1.1 % beyond d/2 + R in a Debug build, where a fixed 1 % allowance failed.)
    const double reach = 0.5 * 0.45e-3 + 3.5e-5;
    for (const BondBreak& b : res.breaks) {
        const double travel = cs.plate_velocity_m_per_s * b.time_s;
        const double widened = reach * (1 + (2.0 / 3.0) * travel / sp.diameter_m);
        CHECK(b.x * b.x + b.y * b.y + b.z * b.z <= widened * widened);
    }
}

TEST_CASE("a failure needs a peak carried by the particle and broken bonds behind the drop",
          "[dem][crush]") {
    // Stiff plate and ball contacts (100x the ball modulus) ring at the first touch: the plate
    // force spikes within nanometres of travel and falls back. That spike is not a peak of the
    // particle and the fall is not a fracture: a failure is a drop after the arming travel with
    // at least failure_min_broken_fraction of the bonds broken.
    const Specimen sp = carve(testing::cubic_lattice(7, 3.5e-5), 0.45e-3, 0.05);
    for (double ball_modulus : {2e9, 2e11}) {
        Material m;
        m.ball_modulus_pa = ball_modulus;
        CrushSettings cs;
        cs.plate_velocity_m_per_s = 0.5;
        const CrushResult res = crush(sp, m, BondProperties::uniform(sp.bond_count()), cs);
        INFO("ball modulus " << ball_modulus << ": " << res.stop_reason << ", peak at "
                             << res.displacement_at_peak_m << " m, broken "
                             << res.bonds_broken_tension + res.bonds_broken_shear << " of "
                             << res.bonds_total << ", drops without breaks "
                             << res.drops_without_breaks);
        REQUIRE(res.failed_by_drop);
        CHECK(res.displacement_at_peak_m > cs.failure_arm_displacement_ratio * sp.diameter_m);
        CHECK(res.bonds_broken_tension + res.bonds_broken_shear >=
              cs.failure_min_broken_fraction * res.bonds_total);
    }
    // The rule itself: with a break fraction no crush can reach, nothing counts as failure and
    // the crush ends at the displacement limit, with no strength.
    CrushSettings strict;
    strict.plate_velocity_m_per_s = 0.5;
    strict.failure_min_broken_fraction = 1.01;
    const CrushResult never =
        crush(sp, Material{}, BondProperties::uniform(sp.bond_count()), strict);
    CHECK_FALSE(never.failed_by_drop);
    CHECK(never.stop_reason == "displacement limit");
    CHECK(never.drops_without_breaks >= 1);
}

TEST_CASE("a faster plate until the first break: the travel follows the two speeds",
          "[dem][crush]") {
    const Specimen sp = carve(testing::cubic_lattice(7, 3.5e-5), 0.45e-3, 0.05);
    CrushSettings cs;
    cs.plate_velocity_m_per_s = 0.5;
    const CrushResult plain = crush(sp, Material{}, BondProperties::uniform(sp.bond_count()), cs);
    cs.elastic_speedup = 4;
    const CrushResult fast = crush(sp, Material{}, BondProperties::uniform(sp.bond_count()), cs);
    REQUIRE(plain.breaks.size() > 2);
    REQUIRE(fast.breaks.size() > 2);
    const double v = cs.plate_velocity_m_per_s;
    // One speed: the travel at a break is v t, as it always was.
    for (const BondBreak& b : plain.breaks) CHECK(b.plate_displacement_m == v * b.time_s);
    // Until the first break the plate moves at 4 v, after it at v: kinematics, exact to the
    // round-off of summing the steps (1e-9 relative).
    const BondBreak& first = fast.breaks.front();
    CHECK(first.plate_displacement_m == Approx(4 * v * first.time_s).epsilon(1e-9));
    for (const BondBreak& b : fast.breaks)
        CHECK(b.plate_displacement_m ==
              Approx(first.plate_displacement_m + v * (b.time_s - first.time_s)).epsilon(1e-9));
    // The elastic branch is rate-independent at these speeds (2 m/s is 1/800 of the balls'
    // wave speed sqrt(E/rho)), so the first bond breaks at nearly the same travel, reached in
    // about a quarter of the steps (measured: 0.6 % less travel, 1/4 of the steps). 10 % and
    // 15 % bound the dynamic lead of the faster plate and the spread of the first break.
    INFO("first break: plain at " << plain.breaks.front().plate_displacement_m << " m, step "
                                  << plain.breaks.front().step << "; fast at "
                                  << first.plate_displacement_m << " m, step " << first.step);
    CHECK(first.plate_displacement_m ==
          Approx(plain.breaks.front().plate_displacement_m).epsilon(0.10));
    CHECK(static_cast<double>(first.step) == Approx(plain.breaks.front().step / 4.0).epsilon(0.15));
    CHECK(fast.steps < plain.steps);
}

// Two crushes of the same particle that must fail the same way, bit for bit.
static void check_same_crush(const CrushResult& r, const CrushResult& reference) {
    CHECK(r.steps == reference.steps);
    CHECK(r.peak_force_n == reference.peak_force_n);
    CHECK(r.displacement_at_peak_m == reference.displacement_at_peak_m);
    CHECK(r.bonds_broken_tension == reference.bonds_broken_tension);
    CHECK(r.bonds_broken_shear == reference.bonds_broken_shear);
    CHECK(r.curve_force_n == reference.curve_force_n);
    CHECK(r.curve_displacement_m == reference.curve_displacement_m);
}

TEST_CASE("the padded sums change no number of a crush", "[dem][crush]") {
    // dem/padded_sums.hpp: where the build has AVX2 or AVX-512 the forces are summed (the bonds' as
    // 256-bit records) in sums padded to four doubles a ball, kept by the scene for all its laws,
    // contacts and walls and taken by the step's last loop; off, they are added into the balls'
    // arrays component by component. The same additions in the same order: a crush to failure
    // (bonds breaking, the broken pairs' contacts, neighbour rebuilds) must be the same bit for
    // bit. (Without AVX2 both runs are the plain one.)
    const Specimen sp = carve(testing::cubic_lattice(8, 3.5e-5), 0.5e-3, 0.05);
    auto run = [&](bool padded) {
        CrushSettings cs;
        cs.plate_velocity_m_per_s = 0.5;
        cs.bond_prefetch = BondPrefetch::off;
        cs.padded_sums = padded;
        return crush(sp, Material{}, BondProperties::uniform(sp.bond_count()), cs);
    };
    const CrushResult plain = run(false);
    REQUIRE(plain.failed_by_drop);
    check_same_crush(run(true), plain);
}

TEST_CASE("the bond kernel's prefetch changes no number of a crush", "[dem][crush]") {
    // dem/bond_law.hpp: prefetching only asks for memory sooner. A lattice particle of more than
    // two blocks of bonds (the prefetch fires in every block but the last), crushed to failure with
    // it always on, always off and chosen by the kernel's timing, must fail the same way bit for
    // bit: the automatic choice, which may differ from run to run, must not show in a result.
    // (492 bonds, four blocks; some 16,500 steps to failure: four periods of the choice)
    const Specimen sp = carve(testing::cubic_lattice(8, 3.5e-5), 0.5e-3, 0.05);
    REQUIRE(sp.bond_count() > 2 * 128);
    auto run = [&](BondPrefetch mode) {
        CrushSettings cs;
        cs.plate_velocity_m_per_s = 0.5;
        cs.bond_prefetch = mode;
        return crush(sp, Material{}, BondProperties::uniform(sp.bond_count()), cs);
    };
    const CrushResult off = run(BondPrefetch::off);
    REQUIRE(off.failed_by_drop);
    for (BondPrefetch mode : {BondPrefetch::on, BondPrefetch::automatic})
        check_same_crush(run(mode), off);
}
