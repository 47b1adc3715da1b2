// The linear contact bond of docs/model.md 2 (PFC's contact bond) driven kinematically (both
// balls' motion prescribed), so every force comes from the law alone; and its batched kernel
// against its reference form, bond by bond.
#include <catch2/catch.hpp>

#include <cmath>
#include <functional>
#include <numbers>
#include <random>

#include "bonded_pair.hpp"
#include "dem/contact_bond.hpp"
#include "dem/scene.hpp"

using namespace rftdem::dem;

namespace {
constexpr double kR = testing::kPairRadius, kDt = testing::kPairTimeStep;
const int kContactBond = bond_law_index("contact_bond");

struct BondedPair : testing::BondedPair {
    explicit BondedPair(BondSpec spec = {}) : testing::BondedPair(with_law(spec)) {}
    static BondSpec with_law(BondSpec s) {
        s.law = kContactBond;
        return s;
    }
};
}  // namespace

TEST_CASE("contact bond: k_n = E A / L, k_s = k_n / k_r, no rotational springs",
          "[dem][contact_bond]") {
    BondSpec s;
    s.stiffness_ratio = 2.0;
    BondedPair p(s);
    const double area = std::numbers::pi * kR * kR, L = 2 * kR;
    CHECK(p.scene.bond_law(p.bond) == kContactBond);
    CHECK(p.params().normal_stiffness_n_per_m == Approx(7e8 / L * area).epsilon(1e-14));
    CHECK(p.params().shear_stiffness_n_per_m == Approx(7e8 / L * area / 2).epsilon(1e-14));
    CHECK(p.params().bending_stiffness_nm_per_rad == 0);
    CHECK(p.params().twist_stiffness_nm_per_rad == 0);
}

TEST_CASE("contact bond: compressed and stretched it is the same linear spring",
          "[dem][contact_bond]") {
    // No separate contact acts while bonded: F = k_n (d - d0) in tension and in compression,
    // so the force on B is -F n exactly (to round-off) at both signs of the stretch.
    for (double v : {1e-2, -1e-2}) {
        BondedPair p;
        p.scene.velocity[p.b] = {v, 0, 0};
        for (int i = 0; i < 2000; ++i) p.scene.step();
        const double k = p.params().normal_stiffness_n_per_m;
        const double stretch = p.scene.position[p.b].x - p.scene.position[p.a].x - 2 * kR;
        CHECK(p.state().normal_force_n == Approx(k * stretch).epsilon(1e-9));
        CHECK(p.scene.force[p.b].x == Approx(-k * stretch).epsilon(1e-9));
        CHECK(p.scene.force[p.a].x == Approx(k * stretch).epsilon(1e-9));  // action = reaction
    }
}

TEST_CASE("contact bond: pulled apart it breaks in tension at F = sigma_c A",
          "[dem][contact_bond]") {
    BondedPair p;
    const double v = 1e-2, area = std::numbers::pi * kR * kR;
    testing::pull_to_break(p, v, 4.5e7 * area);
    // once broken and apart, the pair carries no force
    for (int i = 0; i < 10; ++i) p.scene.step();
    CHECK(p.scene.force[p.b].x == 0);
}

TEST_CASE(
    "contact bond: sheared it breaks at F_s = c A - F_n tan(phi), and compression raises "
    "it",
    "[dem][contact_bond]") {
    const double area = std::numbers::pi * kR * kR, c = 4.5e7,
                 tan_phi = std::tan(std::numbers::pi / 6), v = 1e-2;
    auto shear_at_break = [&](double compression_n, double& normal_at_break) {
        BondedPair p;
        if (compression_n > 0) {
            p.scene.velocity[p.b] = {-v, 0, 0};
            while (p.state().normal_force_n > -compression_n) p.scene.step();
        }
        // B on a circle around A: constant distance, so F_n stays put
        const auto last = p.run_to_break(400000, [&] {
            const Vec3 n = p.state().normal;
            p.scene.velocity[p.b] = Vec3{-n.y, n.x, 0} * v;
        });
        REQUIRE(p.scene.breaks.size() == 1);
        CHECK_FALSE(p.scene.breaks[0].tension);
        normal_at_break = last.normal_force_n;
        return norm(last.shear_force);
    };
    // one step of shear increment k_s v dt relative to the break force
    const double step_rel = (7e8 / (2 * kR) * area * v * kDt) / (c * area);
    double n0, n1;
    const double f0 = shear_at_break(0, n0), f1 = shear_at_break(2e7 * area, n1);
    CHECK(std::abs(n0) < 1e-4 * c * area);
    CHECK(f0 == Approx(c * area).epsilon(2 * step_rel));
    CHECK(f1 == Approx(c * area - n1 * tan_phi).epsilon(2 * step_rel));
    CHECK(f1 / f0 > 1.2);
}

TEST_CASE("contact bond: opposite spins bend nothing (no moments) but shear the contact point",
          "[dem][contact_bond]") {
    // Spins +w and -w about z at arms R: the contact points of A and B move apart tangentially
    // by 2 w R dt per step; a contact bond resists that with its shear spring alone.
    BondedPair p;
    const double omega = 10.0;
    p.scene.spin[p.a] = {0, 0, -omega};
    p.scene.spin[p.b] = {0, 0, omega};
    const int steps = 1000;
    for (int i = 0; i < steps; ++i) p.scene.step();
    const BondState s = p.state();
    CHECK(s.twist_moment_nm == 0);
    CHECK(norm(s.bending_moment) == 0);
    // B's contact point (-R n from B) moves with -w x R n = -w R y per unit time, A's
    // (+R n from A) with -w R y too; the relative tangential motion is zero: no shear either.
    CHECK(norm(s.shear_force) < 1e-12 * p.params().shear_stiffness_n_per_m * omega * kR * kDt);
    // Same-sign spins roll B's contact point against A's: relative speed 2 w R.
    BondedPair q;
    q.scene.spin[q.a] = {0, 0, omega};
    q.scene.spin[q.b] = {0, 0, omega};
    for (int i = 0; i < steps; ++i) q.scene.step();
    const double expected = q.params().shear_stiffness_n_per_m * 2 * omega * kR * kDt * steps;
    CHECK(norm(q.state().shear_force) == Approx(expected).epsilon(1e-3));
}

TEST_CASE("contact bond: a rigid rotation of the pair creates no force", "[dem][contact_bond]") {
    BondedPair p;
    const double omega = 50.0;
    for (int i = 0; i < 20000; ++i) {
        // both balls on a circle about their midpoint, spinning with it
        const Vec3 mid = (p.scene.position[p.a] + p.scene.position[p.b]) * 0.5;
        for (int ball : {p.a, p.b}) {
            const Vec3 r = p.scene.position[ball] - mid;
            p.scene.velocity[ball] = Vec3{-r.y, r.x, 0} * omega;
            p.scene.spin[ball] = {0, 0, omega};
        }
        p.scene.step();
    }
    // 20000 steps of 1e-8 s at 50 rad/s: 0.01 rad. The objective carry keeps the shear force
    // at round-off; the stretch from the chords of the explicit path is O((w dt)^2) per step.
    const double k = p.params().normal_stiffness_n_per_m;
    CHECK(norm(p.state().shear_force) < 1e-9 * k * kR);
    CHECK(std::abs(p.state().normal_force_n) < 1e-6 * k * kR);
}

TEST_CASE("contact bond: the batched kernel equals the reference form, bond by bond",
          "[dem][contact_bond][kernel]") {
    std::mt19937_64 rng(11);
    std::uniform_real_distribution<double> u(-1, 1);
    const int pairs = 300;
    std::vector<double> pos(6 * pairs), vel(6 * pairs), spin(6 * pairs);
    std::vector<ContactBond::Params> params;
    std::vector<BondState> states;
    std::vector<double> radius_a, radius_b;
    auto law = make_contact_bond_law({});
    for (int k = 0; k < pairs; ++k) {
        const double ra = kR * (1 + 0.2 * u(rng)), rb = kR * (1 + 0.2 * u(rng));
        const Vec3 n = [&] {
            Vec3 x{u(rng), u(rng), u(rng)};
            return x * (1.0 / norm(x));
        }();
        const double rest = (ra + rb) * (1 + 0.02 * u(rng));
        radius_a.push_back(ra);
        radius_b.push_back(rb);
        const Vec3 xa{u(rng) * 1e-3, u(rng) * 1e-3, u(rng) * 1e-3};
        // moved since bonding: stretched or compressed by up to 0.1 %, turned a little
        const Vec3 xb =
            xa + (n + Vec3{u(rng), u(rng), u(rng)} * 1e-3) * (rest * (1 + 1e-3 * u(rng)));
        for (int c = 0; c < 3; ++c) {
            pos[6 * k + c] = (&xa.x)[c];
            pos[6 * k + 3 + c] = (&xb.x)[c];
            vel[6 * k + c] = 0.1 * u(rng);
            vel[6 * k + 3 + c] = 0.1 * u(rng);
            spin[6 * k + c] = 100 * u(rng);
            spin[6 * k + 3 + c] = 100 * u(rng);
        }
        BondSpec s;
        // strength forces of 0.4-4 mN against stretch forces of up to ~3 mN (k_n ~ 4e4 N/m,
        // stretch up to 7e-8 m): about a fifth break in tension; the one-step shear forces
        // (~4e-5 N) stay far below the cohesion of 0.04-0.4 N
        s.tensile_strength_pa = 1e5 * (1 + 5 * (u(rng) + 1));
        s.cohesion_pa = 1e7 * (1 + 5 * (u(rng) + 1));
        const LinearContact::Params contact{1e5, 1e5, 0.5};
        law->add(k, 2 * k, 2 * k + 1, ra, rb, rest, n, s, contact);
        params.push_back(ContactBond::make(ra, rb, rest, s.modulus_pa, s.stiffness_ratio,
                                           s.radius_multiplier, s.tensile_strength_pa,
                                           s.cohesion_pa, s.friction_angle_rad));
        BondState st;
        st.normal = n;
        states.push_back(st);
    }
    const double dt = 1e-8;
    std::vector<double> force(6 * pairs, 0.0), torque(6 * pairs, 0.0);
    const int failures =
        law->update_all(pos.data(), vel.data(), spin.data(), dt, force.data(), torque.data());
    int expected_failures = 0;
    for (int k = 0; k < pairs; ++k) {
        auto at = [&](const std::vector<double>& v, int ball) {
            return Vec3{v[3 * ball], v[3 * ball + 1], v[3 * ball + 2]};
        };
        const int a = 2 * k, b = 2 * k + 1;
        const Vec3 d = at(pos, b) - at(pos, a);
        const double dist = norm(d);
        const Vec3 n = d * (1.0 / dist);
        // the arms to the contact point in the middle of the gap: la = d/2 + (ra - rb)/2
        const double half_diff = 0.5 * (radius_a[k] - radius_b[k]);
        const double la = 0.5 * dist + half_diff, lb = 0.5 * dist - half_diff;
        const Vec3 vrel = at(vel, b) - at(vel, a) - cross(at(spin, b) * lb + at(spin, a) * la, n);
        ContactBond::update(params[k], states[k], n, dist, (vrel - n * dot(vrel, n)) * dt,
                            0.5 * dot(at(spin, a) + at(spin, b), n) * dt);
        const int mode = ContactBond::failure(params[k], states[k]);
        expected_failures += mode != 0;
        CHECK(law->failures()[k] == mode);
        const BondState got = law->state(static_cast<std::size_t>(k), dist);
        // the same operations in the same order: equal to the last bit
        CHECK(got.normal_force_n == states[k].normal_force_n);
        CHECK(got.shear_force.x == states[k].shear_force.x);
        CHECK(got.shear_force.y == states[k].shear_force.y);
        CHECK(got.shear_force.z == states[k].shear_force.z);
        // forces: B gets F_s - F_n n, A the opposite; none from a failed bond
        const Vec3 fb = mode ? Vec3{} : states[k].shear_force - n * states[k].normal_force_n;
        CHECK(norm(at(force, b) - fb) <= 1e-15 * norm(fb));
        CHECK(norm(at(force, a) + fb) <= 1e-15 * norm(fb));
        // torques: the shear force at the contact point about each centre
        const Vec3 tb = mode ? Vec3{} : cross(n * (-lb), states[k].shear_force);
        CHECK(norm(at(torque, b) - tb) <= 1e-12 * (norm(tb) + 1e-30));
    }
    CHECK(failures == expected_failures);
    CHECK(failures > 0);
    CHECK(failures < pairs);
}
