// Verifications 1 and 2: the linear contact law (docs/model.md 2).
#include <catch2/catch.hpp>

#include <cmath>
#include <numbers>

#include "dem/scene.hpp"

using namespace rftdem::dem;

TEST_CASE("head-on collision: contact duration pi sqrt(m_eff/k_n) and restitution 1 undamped",
          "[dem][linear]") {
    ContactSettings cs;
    cs.local_damping = 0;  // undamped: an elastic collision
    Scene s(cs);
    const double r = 3.5e-5, rho = 2650, v0 = 0.1;
    const int a = s.add_ball({0, 0, 0}, r, rho);
    const int b = s.add_ball({2 * r + 1e-7, 0, 0}, r, rho);
    s.velocity[a] = {v0, 0, 0};
    s.velocity[b] = {-v0, 0, 0};
    const auto p = LinearContact::ball_ball(cs.ball_modulus_pa, 1, cs.friction_coefficient, r, r);
    const double m_star = 0.5 * s.mass[a];
    const double duration = std::numbers::pi * std::sqrt(m_star / p.normal_stiffness_n_per_m);
    // dt = duration/2000 fixes the start and end of contact to one step (5e-4 relative)
    s.set_fixed_time_step(duration / 2000);
    double t_in = -1, t_out = -1;
    for (int i = 0; i < 20000 && t_out < 0; ++i) {
        s.step();
        const double gap = s.position[b].x - s.position[a].x - 2 * r;
        if (gap < 0 && t_in < 0) t_in = s.time_s();
        if (gap >= 0 && t_in >= 0) t_out = s.time_s();
    }
    REQUIRE(t_out > 0);
    // measured duration within two steps (entry and exit each resolved to one step)
    CHECK(std::abs((t_out - t_in) - duration) <= 2 * s.time_step() + 1e-18);
    // velocity Verlet restores the elastic energy to O((omega dt)^2) ~ 2.5e-6
    const double e = (s.velocity[b].x - s.velocity[a].x) / (2 * v0);  // separation / approach speed
    CHECK(e == Approx(1.0).margin(1e-4));
    // no tangential force or spin appears in a central collision
    CHECK(std::abs(s.velocity[a].y) < 1e-15);
}

namespace {
// One ball, rotation locked (so it slides instead of rolling), pressed on a wall by
// an external normal force N and pushed sideways by T.
struct SlidingBall {
    Scene scene;
    int ball;
    double normal_n, push_n, mu;
    SlidingBall(double push_over_limit) : scene(ContactSettings{}) {
        const double r = 3.5e-5;
        mu = 0.577;
        ball = scene.add_ball({0, 0, r}, r, 2650);
        scene.add_wall({0, 0, 0}, {0, 0, 1});
        scene.flags[ball] = kFixRotation;
        normal_n = 1e-3;
        push_n = push_over_limit * mu * normal_n;
        scene.set_external_force(ball, {push_n, 0, -normal_n});
        scene.set_time_step_safety(0.2);
    }
};
}  // namespace

TEST_CASE("ball on a wall: stuck below mu N and friction mu N once sliding", "[dem][linear]") {
    SECTION("stuck") {
        SlidingBall t(0.8);
        t.scene.run(200000);
        const Vec3 fs = t.scene.wall_shear_force(0, t.ball);
        // at rest the static friction balances the push exactly (local damping removes
        // the oscillation; residual 1e-6 relative after 2e5 steps)
        CHECK(fs.x == Approx(-t.push_n).epsilon(1e-6));
        CHECK(std::abs(t.scene.velocity[t.ball].x) < 1e-9);
        CHECK_FALSE(t.scene.wall_contact_sliding(0, t.ball));
    }
    SECTION("sliding") {
        SlidingBall t(1.5);
        t.scene.run(20000);
        const Vec3 fs = t.scene.wall_shear_force(0, t.ball);
        const double fn =
            t.normal_n;  // at rest normally, the wall force equals N (to 1e-6 after damping)
        CHECK(t.scene.wall_contact_sliding(0, t.ball));
        // Coulomb: |F_s| = mu |F_n|; F_n is the current wall normal force, F_s is capped at
        // exactly mu k_n U_n, so compare with the normal force of the same step
        const double overlap = t.scene.radius[t.ball] - t.scene.position[t.ball].z;
        const double kn =
            LinearContact::ball_wall(2e9, 1, t.mu, t.scene.radius[t.ball]).normal_stiffness_n_per_m;
        CHECK(-fs.x == Approx(t.mu * kn * overlap).epsilon(1e-12));
        CHECK(kn * overlap == Approx(fn).epsilon(1e-6));
        CHECK(t.scene.velocity[t.ball].x > 0);
    }
}
