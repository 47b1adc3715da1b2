// Verification 4: a straight chain of bonded balls as a cantilever, tip
// deflection against Euler-Bernoulli beam theory for the bond's E and I.
#include <catch2/catch.hpp>

#include <cmath>
#include <numbers>

#include "dem/scene.hpp"

using namespace rftdem::dem;

TEST_CASE("bonded chain cantilever: tip deflection P l^3 / (3 E I)", "[dem][bond][beam]") {
    const int n = 21;
    const double r = 3.5e-5, spacing = 2 * r,
                 load = 1e-6;  // N: deflection ~ 1e-3 of the length, geometrically linear
    ContactSettings cs;
    cs.local_damping = 0.7;  // only the static end state is checked
    Scene s(cs);
    for (int i = 0; i < n; ++i) s.add_ball({i * spacing, 0, 0}, r, 2650);
    BondSpec bond;
    bond.tensile_strength_pa = bond.cohesion_pa = 1e12;  // the beam must not break
    for (int i = 0; i + 1 < n; ++i) s.add_bond(i, i + 1, bond);
    s.flags[0] = kFixTranslation | kFixRotation;  // clamped root
    s.external_force[n - 1] = {0, 0, -load};
    double previous = 0, deflection = 0;
    for (int block = 0; block < 40; ++block) {
        s.run(20000);
        previous = deflection;
        deflection = -s.position[n - 1].z;
    }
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
