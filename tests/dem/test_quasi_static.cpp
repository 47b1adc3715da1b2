// Verification 7 (slow): the homogeneous 1.18 mm crush is quasi-static at
// the default plate velocity: halving it changes sigma by less than 2 %.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdlib>

#include "dem/crush.hpp"
#include "dem/packing.hpp"

using namespace rftdem::dem;

TEST_CASE("1.18 mm crush: halving the default plate velocity changes sigma by < 2 %",
          "[dem][slow]") {
    const char* env = std::getenv("RFTDEM_PACKING_CACHE");
    const Packing packing = load_or_build_packing(PackingParams{}, env ? env : "packing-cache");
    const Specimen sp = carve(packing, 1.18e-3, 0.05);
    const BondProperties bp = BondProperties::uniform(sp.bond_count());
    // The failure path has bifurcations: a round-off-level change (summation order, the
    // time-step factor) moves sigma by 2-5 % (one standard deviation) at any velocity.
    // So sigma at each velocity is the mean over three time-step factors around the
    // default (0.8), and the velocity effect is judged against that noise; the loading
    // branch before the peak does not bifurcate and is compared run against run.
    struct Runs {
        double mean, variance;   // of sigma over the three factors
        CrushResult at_default;  // factor 0.8
    };
    auto strength = [&](double velocity) {
        Runs out{};
        double s[3];
        int i = 0;
        for (double safety : {0.75, 0.8, 0.85}) {
            CrushSettings cs;
            cs.plate_velocity_m_per_s = velocity;
            cs.time_step_safety = safety;
            CrushResult r = crush(sp, Material{}, bp, cs);
            REQUIRE(r.failed_by_drop);
            s[i++] = r.crushing_strength_mpa;
            if (safety == 0.8) out.at_default = std::move(r);
        }
        out.mean = (s[0] + s[1] + s[2]) / 3;
        for (double x : s) out.variance += (x - out.mean) * (x - out.mean) / 2;
        return out;
    };
    const double v = CrushSettings{}.plate_velocity_m_per_s;
    const Runs fast = strength(v), slow = strength(0.5 * v);

    // (1) Loading is quasi-static: at the same plate displacement, from 20 % to 80 % of
    // the displacement at the peak, the force at v/2 is within 2 % of the force at v
    // (docs/model.md 5's tolerance; inertia would show here as a velocity-dependent force).
    const CrushResult& a = fast.at_default;
    const CrushResult& b = slow.at_default;
    auto force_at = [](const CrushResult& r,
                       double u) {  // linear interpolation in the recorded curve
        const auto& x = r.curve_displacement_m;
        std::size_t k = 1;
        while (k + 1 < x.size() && x[k] < u) ++k;
        const double t = (u - x[k - 1]) / (x[k] - x[k - 1]);
        return r.curve_force_n[k - 1] + t * (r.curve_force_n[k] - r.curve_force_n[k - 1]);
    };
    double worst = 0;
    for (double f = 0.2; f <= 0.8001; f += 0.1) {
        const double u = f * a.displacement_at_peak_m;
        worst = std::max(worst, std::abs(force_at(b, u) / force_at(a, u) - 1));
    }
    CHECK(worst < 0.02);

    // (2) sigma: the difference of the two means of three carries their sampling noise,
    // allowed at 2 standard errors. (Measured with the current kernel: 15.00 +- 0.22 MPa
    // at 0.2 m/s, 15.05 +- 0.41 at 0.1 m/s, a 0.3 % difference; earlier summation orders
    // gave 15.04 +- 0.16 and 14.67 +- 0.19. At 0.4 m/s sigma is ~7 % above 0.2.)
    const double noise = 2 * std::sqrt(fast.variance / 3 + slow.variance / 3);
    CHECK(std::abs(fast.mean - slow.mean) < 0.02 * slow.mean + noise);
    // The allowance is only meaningful while the single-run scatter is round-off sized:
    // the pooled standard deviation stays below 5 % of sigma (measured 2-5 %).
    CHECK(std::sqrt(0.5 * (fast.variance + slow.variance)) < 0.05 * slow.mean);
}
