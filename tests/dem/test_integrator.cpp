// docs/model.md 3: velocity Verlet with local non-viscous damping, against the analytic
// decay of a damped linear oscillator.
#include <catch2/catch.hpp>

#include <cmath>
#include <numbers>
#include <vector>

#include "dem/scene.hpp"

using namespace rftdem::dem;

TEST_CASE("local damping: kinetic energy falls by (1-beta)/(1+beta) per half cycle",
          "[dem][integrator]") {
    // A ball on a bond to a fixed ball oscillates axially. With local damping the force
    // is F(1+beta) while the ball moves away from rest and F(1-beta) while it returns,
    // so the peak kinetic energy falls by (1-beta)/(1+beta) every half cycle, exactly
    // for the continuous oscillator.
    for (double beta : {0.2, 0.5}) {
        ContactSettings cs;
        cs.local_damping = beta;
        Scene s(cs);
        const double r = 3.5e-5;
        const int a = s.add_ball({0, 0, 0}, r, 2650);
        const int b = s.add_ball({2.02 * r, 0, 0}, r, 2650);  // 1 % gap: no linear contact
        const int bond = s.add_bond(a, b, {});
        s.flags[a] = kFixTranslation | kFixRotation;
        s.position[b].x += 1e-3 * r;  // stretch, release from rest
        const double k = s.bond_params(bond).normal_stiffness_n_per_m;
        const double period = 2 * std::numbers::pi * std::sqrt(s.mass[b] / k);
        s.set_fixed_time_step(period / 400);
        std::vector<double> peaks;
        double previous = 0, before = 0;
        for (int i = 0; i < 2000; ++i) {
            s.step();
            const double v2 = s.velocity[b].x * s.velocity[b].x;
            if (previous > before && previous > v2) peaks.push_back(previous);
            before = previous;
            previous = v2;
        }
        REQUIRE(peaks.size() >= 4);
        // The sampled peak misses the true one by O((2 pi/400)^2) and the discrete scheme
        // differs from the continuous one by O(omega dt) at each damping switch: 2 % bounds both.
        const double expected = (1 - beta) / (1 + beta);
        for (std::size_t i = 1; i < 4; ++i)
            CHECK(peaks[i] / peaks[i - 1] == Approx(expected).epsilon(2e-2));
    }
}
