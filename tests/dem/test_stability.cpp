// Verification 6: a time step far above the stable limit is reported as
// unstable, never returned as a number; the same inputs give bit-identical results.
#include <catch2/catch.hpp>

#include <cmath>
#include <string>

#include "dem/crush.hpp"
#include "dem/scene.hpp"
#include "lattice.hpp"

using namespace rftdem::dem;

namespace {
Specimen lattice_particle() {
    const Packing p = testing::cubic_lattice(7, 3.5e-5);  // 0.49 mm cube
    return carve(p, 0.45e-3, 0.05);
}
}  // namespace

TEST_CASE("a time step three times the critical estimate is detected as unstable",
          "[dem][stability]") {
    const Specimen sp = lattice_particle();
    REQUIRE(sp.bond_count() > 0);
    const BondProperties bp = BondProperties::uniform(sp.bond_count());
    CrushSettings cs;
    cs.plate_velocity_m_per_s = 0.5;
    cs.max_steps = 3000;
    const CrushResult ok = crush(sp, Material{}, bp, cs);
    REQUIRE(ok.peak_force_n > 0);
    const double critical = ok.time_step_s / cs.time_step_safety;
    cs.fixed_time_step_s = 3 * critical;
    bool thrown = false;
    try {
        crush(sp, Material{}, bp, cs);
    } catch (const InstabilityError& e) {
        thrown = true;
        CHECK(std::string(e.what()).find("unstable at step") != std::string::npos);
        CHECK(e.step() < cs.max_steps);
    }
    CHECK(thrown);
    // just below the velocity Verlet limit (>= sqrt(2) of the estimate) it still runs
    cs.fixed_time_step_s = 1.0 * critical;
    CHECK_NOTHROW(crush(sp, Material{}, bp, cs));
}

TEST_CASE("the same inputs give bit-identical crush results", "[dem][stability]") {
    const Specimen sp = lattice_particle();
    const BondProperties bp = BondProperties::uniform(sp.bond_count());
    CrushSettings cs;
    cs.plate_velocity_m_per_s = 2.0;  // fast, so bonds break within the run
    cs.max_steps = 20000;
    const CrushResult a = crush(sp, Material{}, bp, cs), b = crush(sp, Material{}, bp, cs);
    REQUIRE(a.breaks.size() > 0);  // the comparison covers the failure path
    CHECK(a.peak_force_n == b.peak_force_n);
    CHECK(a.steps == b.steps);
    CHECK(a.curve_force_n == b.curve_force_n);
    CHECK(a.curve_displacement_m == b.curve_displacement_m);
    REQUIRE(a.breaks.size() == b.breaks.size());
    for (std::size_t i = 0; i < a.breaks.size(); ++i) {
        CHECK(a.breaks[i].step == b.breaks[i].step);
        CHECK(a.breaks[i].x == b.breaks[i].x);
    }
}

TEST_CASE("the time step follows the actual per-bond stiffness", "[dem][stability]") {
    // docs/model.md 3: dt from the actual stiffnesses. A bonded pair with a 1 % gap (no linear
    // contact): K is linear in the bond modulus, so dt scales as 1/sqrt(E) exactly.
    auto pair_dt = [](double modulus) {
        Scene s;
        s.add_ball({0, 0, 0}, 3.5e-5, 2650);
        s.add_ball({7.07e-5, 0, 0}, 3.5e-5, 2650);
        BondSpec b;
        b.modulus_pa = modulus;
        s.add_bond(0, 1, b);
        s.initialize();
        return s.critical_time_step();
    };
    CHECK(pair_dt(7e8) / pair_dt(20 * 7e8) == Approx(std::sqrt(20.0)).epsilon(1e-12));
    // In the lattice particle a ball carries ~6 contacts (k_n + k_s each) and ~6 bonds of
    // 0.35 k_n + 0.35 k_s: one bond 20 times stiffer adds ~13 k_n, nearly doubling K of
    // its balls, so dt falls to ~0.7 of the uniform one (any value below 0.8 shows it).
    const Specimen sp = lattice_particle();
    BondProperties bp = BondProperties::uniform(sp.bond_count());
    CrushSettings cs;
    cs.max_steps = 10;
    const double uniform_dt = crush(sp, Material{}, bp, cs).time_step_s;
    bp.modulus_pa[sp.bond_count() / 2] *= 20;
    const double stiff_dt = crush(sp, Material{}, bp, cs).time_step_s;
    CHECK(stiff_dt < 0.8 * uniform_dt);
}

TEST_CASE("a marginally unstable time step, whose growth the damping absorbs, is detected",
          "[dem][stability]") {
    // On this regular lattice the velocity Verlet limit lies between 1.4 and 1.7 times the
    // critical estimate (Gershgorin's bound, sqrt(2), is nearly tight on a lattice). At 2x
    // the unstable modes grow only slowly against the local damping: the energy held by the
    // balls stayed within its budget, and the run returned a peak force with spurious bond
    // breaks. The damping loss those modes cost is what gives them away.
    const Specimen sp = lattice_particle();
    const BondProperties bp = BondProperties::uniform(sp.bond_count());
    CrushSettings cs;
    cs.plate_velocity_m_per_s = 0.5;
    cs.max_steps = 3000;
    const double critical = crush(sp, Material{}, bp, cs).time_step_s / cs.time_step_safety;
    cs.fixed_time_step_s = critical;  // the reference: 3000 steps of the critical estimate
    const CrushResult ok = crush(sp, Material{}, bp, cs);
    REQUIRE(ok.breaks.empty());  // the reference stays elastic: any break would be spurious
    cs.fixed_time_step_s = 2.0 * critical;
    cs.max_steps = 1500;  // the same plate travel
    CHECK_THROWS_AS(crush(sp, Material{}, bp, cs), InstabilityError);
    // 1.4x is stable: the same elastic peak over the same travel (the time step changes the
    // sampling of the force, 0.1 % here)
    cs.fixed_time_step_s = 1.4 * critical;
    cs.max_steps = static_cast<long long>(3000 / 1.4);
    const CrushResult fast = crush(sp, Material{}, bp, cs);
    CHECK(fast.breaks.empty());
    CHECK(fast.peak_force_n == Approx(ok.peak_force_n).epsilon(2e-3));
}

TEST_CASE("the rotational inertia scale lengthens the step exactly where rotation sets it",
          "[dem][stability]") {
    // dt = safety x min over balls of min(sqrt(m/K), sqrt(s I/K_r)) (docs/model.md 3), so
    // with A = min sqrt(m/K) and B = min sqrt(I/K_r): dt(s) = safety x min(A, sqrt(s) B).
    // At s = 1000 the translation sets it (A); at s = 1 the rotation does (B < A, the
    // lattice's bonds' rotational springs); in between the formula holds to round-off.
    const Specimen sp = lattice_particle();
    const BondProperties bp = BondProperties::uniform(sp.bond_count());
    CrushSettings cs;
    cs.max_steps = 10;
    auto dt = [&](double scale) {
        Material m;
        m.rotational_inertia_scale = scale;
        return crush(sp, m, bp, cs).time_step_s;
    };
    const double rotation = dt(1.0), translation = dt(1000.0);
    REQUIRE(rotation < translation);
    REQUIRE(std::sqrt(1000.0) * rotation > translation);
    for (double s : {1.5, 2.0, 3.0})
        CHECK(dt(s) == Approx(std::min(translation, std::sqrt(s) * rotation)).epsilon(1e-12));
    Material bad;
    bad.rotational_inertia_scale = 0.5;
    CHECK_THROWS_AS(crush(sp, bad, bp, cs), std::invalid_argument);
}

namespace {
// Forty free balls of radius r, 10 r apart on a line (nothing touches: no force acts, so every
// velocity stays as set and each position moves by v dt a step), the time step fixed.
constexpr double kRadius = 3.5e-5, kDt = 1e-7;
Scene free_balls(double skin_m = -1) {
    Scene s;
    for (int i = 0; i < 40; ++i) s.add_ball({10 * kRadius * i, 0, 0}, kRadius, 2650);
    s.set_fixed_time_step(kDt);
    s.skin_m = skin_m;  // <= 0: the default
    s.initialize();
    return s;
}
}  // namespace

TEST_CASE("the contact search reruns at the first step a ball has moved more than half the skin",
          "[dem][stability]") {
    // The default skin is 0.1 r, so the search reruns once a ball is more than 0.05 r from where
    // the last search saw it. A ball moving 0.05 r / 10.5 a step passes that during step 11, and
    // again 11 steps after the new search. Along a diagonal each component moves |d| / sqrt(3)
    // (where a per-component bound is loosest); along an axis, all of |d| is in one component.
    const double per_step = 0.05 * kRadius / 10.5;
    for (const Vec3 direction : {Vec3{1, 1, 1} * (1 / std::sqrt(3.0)), Vec3{0, 0, -1}}) {
        for (int mover : {0, 17, 39}) {  // the first, a middle and the last lane
            Scene s = free_balls();
            s.velocity[mover] = direction * (per_step / kDt);
            const std::int64_t start = s.neighbour_rebuilds();
            for (int step = 1; step <= 23; ++step) {
                s.step();
                const std::int64_t expected = step < 11 ? 0 : step < 22 ? 1 : 2;
                CHECK(s.neighbour_rebuilds() - start == expected);
            }
        }
    }
}

TEST_CASE("a ball moving more than a quarter of the smallest radius in one step stops the run",
          "[dem][stability]") {
    // Every ball at 0.2 r a step: far above what the whole assembly may move in sum, so the
    // ball-by-ball check runs, and finds none beyond the limit.
    for (const double skin : {-1.0, 2 * kRadius}) {
        Scene s = free_balls(skin);
        for (Vec3& v : s.velocity) v = Vec3{1, 1, 1} * (0.2 * kRadius / kDt / std::sqrt(3.0));
        CHECK_NOTHROW(s.run(3));
    }
    // One ball at 0.26 r a step, diagonally (each component 0.15 r): the step that moves it
    // stops. With the default skin (0.1 r) its move calls for the ball-by-ball check as well as
    // its speed; with a skin of 2 r (half of it never reached), only its speed does.
    for (const double skin : {-1.0, 2 * kRadius})
        for (int mover : {0, 17, 39}) {
            Scene s = free_balls(skin);
            s.run(2);
            s.velocity[mover] = Vec3{-1, 1, 1} * (0.26 * kRadius / kDt / std::sqrt(3.0));
            try {
                s.step();
                FAIL("no instability reported");
            } catch (const InstabilityError& e) {
                CHECK(e.step() == 2);
                CHECK(std::string(e.what()).find("more than 25%") != std::string::npos);
            }
        }
    // A NaN velocity stops the run and says so.
    for (const double skin : {-1.0, 2 * kRadius}) {
        Scene s = free_balls(skin);
        s.velocity[17].y = std::nan("");
        CHECK_THROWS_WITH(s.step(), Catch::Contains("NaN or infinite"));
    }
}
