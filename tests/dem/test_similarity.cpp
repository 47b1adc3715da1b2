// The similarity of the model (docs/model.md 7.1), which the calibration's default route
// rests on: every law is linear in displacement with stress-based strengths, so multiplying
// all moduli and strengths by s multiplies every force by s, and with the plate velocity
// multiplied by sqrt(s) the time step shrinks by 1/sqrt(s) and the motion is the same step
// for step. Checked on a 1.0 mm particle whose bond strengths vary from bond to bond (so the
// failure is not that of a uniform particle).
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdlib>

#include "dem/crush.hpp"
#include "dem/packing.hpp"

using namespace rftdem::dem;

namespace {

struct Scaled {
    Material material;
    BondProperties bonds;
    CrushSettings settings;
};

Scaled scaled(const Specimen& sp, double s) {
    Scaled out;
    out.bonds = BondProperties::uniform(sp.bond_count());
    for (std::size_t b = 0; b < sp.bond_count(); ++b) {
        // A fixed, irregular pattern of strength coefficients in [0.5, 1.5].
        const double c = 1.0 + 0.5 * std::sin(12.9898 * static_cast<double>(b) + 0.5);
        out.bonds.tensile_strength_pa[b] *= c * s;
        out.bonds.cohesion_pa[b] *= c * s;
        out.bonds.modulus_pa[b] *= s;
    }
    out.material.ball_modulus_pa *= s;
    out.settings.plate_velocity_m_per_s *= std::sqrt(s);
    return out;
}

double force_at(const CrushResult& r, double u) {  // linear interpolation in the recorded curve
    const auto& x = r.curve_displacement_m;
    std::size_t k = 1;
    while (k + 1 < x.size() && x[k] < u) ++k;
    const double t = (u - x[k - 1]) / (x[k] - x[k - 1]);
    return r.curve_force_n[k - 1] + t * (r.curve_force_n[k] - r.curve_force_n[k - 1]);
}

}  // namespace

TEST_CASE("scaling all moduli and strengths by s scales every force by s (velocity x sqrt(s))",
          "[dem][slow][similarity]") {
    const char* env = std::getenv("RFTDEM_PACKING_CACHE");
    const Packing packing = load_or_build_packing(PackingParams{}, env ? env : "packing-cache");
    const Specimen sp = carve(packing, 1.0e-3, 0.05);
    auto run = [&](double s) {
        const Scaled c = scaled(sp, s);
        return crush(sp, c.material, c.bonds, c.settings);
    };
    const CrushResult base = run(1.0);
    REQUIRE(base.failed_by_drop);

    // s = 4: every scaling is by a power of two (forces x4, velocity x2, time step /2 since
    // sqrt(m / 4K) = sqrt(m / K) / 2 exactly), which floating point carries without rounding,
    // so the run is the same step for step and the peak force is exactly 4 times the base one.
    const CrushResult four = run(4.0);
    CHECK(four.steps == base.steps);
    CHECK(four.bonds_broken_tension == base.bonds_broken_tension);
    CHECK(four.bonds_broken_shear == base.bonds_broken_shear);
    CHECK(four.displacement_at_peak_m == base.displacement_at_peak_m);
    CHECK(four.peak_force_n == 4.0 * base.peak_force_n);
    CHECK(four.time_step_s == 0.5 * base.time_step_s);

    // s = 3: the same in exact arithmetic; in floating point each operation rounds
    // differently, and every discrete event (a contact forming, a bond breaking before the peak)
    // is a point where round-off can shift the path by a step. The loading branch before the
    // peak stays close: measured 8e-4 relative at the same plate displacement, allowed 0.5 %
    // (the quasi-static check allows 2 % for a halved velocity). The peak sits on a bifurcating
    // failure path, where round-off-level changes move sigma by 2-5 %
    // (tests/dem/test_quasi_static.cpp; measured here 3 %), so it is allowed 10 %.
    const CrushResult three = run(3.0);
    REQUIRE(three.failed_by_drop);
    double worst = 0;
    for (double f = 0.2; f <= 0.8001; f += 0.1) {
        const double u = f * base.displacement_at_peak_m;
        worst = std::max(worst, std::abs(force_at(three, u) / (3.0 * force_at(base, u)) - 1));
    }
    const double peak = three.peak_force_n / (3.0 * base.peak_force_n) - 1;
    WARN("similarity s = 3: pre-peak force deviation "
         << worst << ", peak force deviation " << peak << ", steps " << three.steps << " against "
         << base.steps << "; s = 4: peak ratio " << four.peak_force_n / base.peak_force_n);
    CHECK(worst < 5e-3);
    CHECK(std::abs(peak) < 0.10);
}
