// Verification 4: a straight chain of bonded balls as a cantilever, tip
// deflection against Euler-Bernoulli beam theory for the bond's E and I.
#include <catch2/catch.hpp>

#include <cmath>
#include <numbers>

#include "dem/scene.hpp"

using namespace rftdem::dem;

namespace {
struct Beam {
    double deflection, previous, time_step_s;
};

// The static tip deflection of a chain of n bonded balls clamped at ball 0 under a tip load,
// after `blocks` x 20,000 steps; every ball's moment of inertia times inertia_scale.
Beam cantilever(int n, double r, double load, double inertia_scale, int blocks = 40) {
    const double spacing = 2 * r;
    ContactSettings cs;
    cs.local_damping = 0.7;  // only the static end state is checked
    Scene s(cs);
    for (int i = 0; i < n; ++i) s.add_ball({i * spacing, 0, 0}, r, 2650);
    for (double& inertia : s.inertia) inertia *= inertia_scale;
    BondSpec bond;
    bond.tensile_strength_pa = bond.cohesion_pa = 1e12;  // the beam must not break
    for (int i = 0; i + 1 < n; ++i) s.add_bond(i, i + 1, bond);
    s.flags[0] = kFixTranslation | kFixRotation;  // clamped root
    s.set_external_force(n - 1, {0, 0, -load});
    s.initialize();
    Beam b{0, 0, s.time_step()};
    for (int block = 0; block < blocks; ++block) {
        s.run(20000);
        b.previous = b.deflection;
        b.deflection = -s.position[n - 1].z;
    }
    return b;
}
}  // namespace

TEST_CASE("bonded chain cantilever: tip deflection P l^3 / (3 E I)", "[dem][bond][beam]") {
    const int n = 21;
    const double r = 3.5e-5, spacing = 2 * r,
                 load = 1e-6;  // N: deflection ~ 1e-3 of the length, geometrically linear
    const Beam beam = cantilever(n, r, load, 1.0);
    const double deflection = beam.deflection, previous = beam.previous;
    // converged: the last block changed the deflection by < 1e-6 of it
    REQUIRE(std::abs(deflection - previous) < 1e-6 * deflection);
    const double modulus = 7e8, area = std::numbers::pi * r * r,
                 inertia = std::numbers::pi * std::pow(r, 4) / 4;
    const double length = (n - 1) * spacing;
    const double euler_bernoulli = load * std::pow(length, 3) / (3 * modulus * inertia);
    // The chain is the midpoint-rule discretisation of the beam (bond j carries the moment
    // P a_j over one spacing) plus the bond shear springs: exactly
    //   delta = P L/(E I) sum a_j^2 + (n-1) P L/(E A),  with L = R_A + R_B = spacing.
    double sum_a2 = 0;
    for (int j = 0; j + 1 < n; ++j) sum_a2 += std::pow((n - 1.5 - j) * spacing, 2);
    const double discrete =
        load * spacing / (modulus * inertia) * sum_a2 + (n - 1) * load * spacing / (modulus * area);
    // Against the discrete solution: the geometric non-linearity ((deflection/length)^2 ~ 1e-6)
    // and the relaxation residue leave < 1e-4.
    CHECK(deflection == Approx(discrete).epsilon(1e-4));
    // Against Euler-Bernoulli: the midpoint rule (-spacing^2/(4 l^2) = -0.06 %) and the
    // shear springs (+3 I/(A l^2) = +0.05 %) are the only differences; 0.2 % bounds both.
    CHECK(deflection == Approx(euler_bernoulli).epsilon(2e-3));
}

TEST_CASE("a scaled rotational inertia leaves the static deflection and lengthens the step",
          "[dem][bond][beam]") {
    // The statics do not contain I: with every ball's inertia 4 times the sphere's, the
    // relaxed tip deflection is the same to the relaxation residue (below 1e-6 of it per block
    // at convergence; 1e-5 bounds the difference of two such end states). A shorter chain than
    // above relaxes in fewer steps (its slowest mode is faster), which keeps the test cheap.
    const int n = 11, blocks = 12;
    const double r = 3.5e-5, load = 1e-6;
    const Beam plain = cantilever(n, r, load, 1.0, blocks),
               heavy = cantilever(n, r, load, 4.0, blocks);
    REQUIRE(std::abs(plain.deflection - plain.previous) < 1e-6 * plain.deflection);
    REQUIRE(std::abs(heavy.deflection - heavy.previous) < 1e-6 * heavy.deflection);
    CHECK(heavy.deflection == Approx(plain.deflection).epsilon(1e-5));
    // Each chain ball's rotational springs (the bonds' bending, twist and shear-at-the-arm
    // terms, and those of the linear contact the touching neighbours count) give I/K_r below
    // m/K: the rotation sets the step, so 4 x I lengthens it, by at most sqrt(4) (the exact
    // min(sqrt(m/K), sqrt(s I/K_r)) is checked in test_stability.cpp).
    CHECK(heavy.time_step_s > 1.1 * plain.time_step_s);
    CHECK(heavy.time_step_s <= 2.0 * plain.time_step_s * (1 + 1e-12));
}

TEST_CASE("the padded sums take an external force set between steps", "[dem][bond][beam]") {
    // dem/padded_sums.hpp: where the build has AVX2 or AVX-512 the scene sums the forces of the
    // bonds, the unbonded contacts and the walls in padded sums, which the step's last loop takes a
    // chunk of balls at a time and restarts from the external force for the next step; off,
    // every step starts the balls' sums from it. A tip load that changes (and a second one that
    // appears) between steps must act from the next step on the same way, bit for bit. Chains of
    // 7 bonded balls (less than one group of eight, a group of four and a tail) and 301 (more than
    // one chunk, a partial group at the end), the root clamped (the fixed-ball loop), each third
    // ball resting on an unbonded ball that sits on a wall below (contacts and a wall in the sums).
    // Without AVX2 both runs take the plain path.
    for (const int n : {7, 301}) {
        auto run = [n](bool padded) {
            Scene s(ContactSettings{});
            const double r = 3.5e-5;
            for (int i = 0; i < n; ++i) s.add_ball({i * 2 * r, 0, 0}, r, 2650);
            BondSpec bond;
            bond.tensile_strength_pa = bond.cohesion_pa = 1e12;
            for (int i = 0; i + 1 < n; ++i) s.add_bond(i, i + 1, bond);
            for (int i = 0; i < n; i += 3) s.add_ball({i * 2 * r, 0, -1.998 * r}, r, 2650);
            s.add_wall({0, 0, -2.997 * r}, {0, 0, 1});
            s.flags[0] = kFixTranslation | kFixRotation;
            s.set_padded_sums(padded);
            s.set_external_force(n - 1, {0, 0, -1e-6});
            s.run(300);
            s.set_external_force(n - 1, {0, 2e-7, -3e-6});
            s.set_external_force(n / 2, {1e-7, 0, 0});
            s.run(300);
            return s;
        };
        const Scene plain = run(false), padded = run(true);
        // the comparison is not of a scene at rest: the loads and the resting balls moved the
        // chain (by far more than its rounding), which presses on them and they on the wall
        CHECK(std::abs(plain.position[n - 1].z) > 1e-9);
        REQUIRE(!plain.contact_forces().a.empty());
        CHECK(plain.walls[0].force_on_wall.z < 0);
        bool same = true;
        for (std::size_t i = 0; i < plain.ball_count(); ++i)
            for (int c = 0; c < 3; ++c)
                same = same && (&plain.position[i].x)[c] == (&padded.position[i].x)[c] &&
                       (&plain.velocity[i].x)[c] == (&padded.velocity[i].x)[c] &&
                       (&plain.spin[i].x)[c] == (&padded.spin[i].x)[c] &&
                       (&plain.force[i].x)[c] == (&padded.force[i].x)[c] &&
                       (&plain.torque[i].x)[c] == (&padded.torque[i].x)[c];
        CHECK(same);
        CHECK(plain.walls[0].force_on_wall.z == padded.walls[0].force_on_wall.z);
        // The step's energy sums (read only by the crush's energy checks) are added a chunk at a
        // time with padded sums, once over all balls without: the same terms in other groups,
        // so the same to a few ulp of the sum of positive terms (1e-12).
        CHECK(padded.last_kinetic_energy() == Approx(plain.last_kinetic_energy()).epsilon(1e-12));
        CHECK(padded.damping_activity() == Approx(plain.damping_activity()).epsilon(1e-12));
    }
}
