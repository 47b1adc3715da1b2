// The checks between a study's keys, after every key has passed its own: the bond law's
// keys, the Monte Carlo and sequential settings, the field; then each declared section's own.
#include "uq/study/keys.hpp"
#include "uq/stats/control_variate.hpp"

#include "dem/bond_law.hpp"
#include "field/kernel.hpp"
#include "field/sampler.hpp"
#include "uq/study/paths.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <functional>
#include <limits>
#include <map>
#include <set>

namespace rftdem::uq::schema_detail {

// A bond key that the chosen law does not read, set away from its default or swept, would be
// accepted and change nothing: identical cells at the cost of distinct ones.
void validate_law_keys(const Study& s,
                       const std::function<std::string(const std::string&)>& where) {
    const auto& law =
        dem::bond_laws().at(static_cast<std::size_t>(dem::bond_law_index(s.bond.law)));
    static const Study defaults{};
    for (const auto& e : schema()) {
        if (e.key.rfind("bond.", 0) != 0 || e.key == "bond.law" || law_reads(law, e.key)) continue;
        const bool swept = std::any_of(s.sweeps.begin(), s.sweeps.end(),
                                       [&](const Sweep& w) { return w.key == e.key; });
        if (!swept && e.get(s) == e.get(defaults)) continue;
        fail(where(e.key), e.key, format_value(e.get(s)),
             fmt::format("the bond law '{}' does not read this key{}; remove it, or choose a law "
                         "that reads it",
                         s.bond.law, swept ? " (it is swept)" : ""));
    }
}

// Checks between keys. `line_of` gives the line of a key in the file (0: default).
void validate_cross(const Study& s, const std::function<std::string(const std::string&)>& where) {
    validate_law_keys(s, where);
    const auto& mc = s.monte_carlo;
    const bool targets = mc.target_strength_half_width > 0 || mc.target_modulus_half_width > 0;
    if (mc.max_realizations > 0 && mc.max_realizations < mc.realizations)
        fail(where("monte_carlo.max_realizations"), "monte_carlo.max_realizations",
             std::to_string(mc.max_realizations),
             fmt::format("below monte_carlo.realizations = {}, the first checkpoint",
                         mc.realizations));
    if (mc.max_realizations > 0 && !targets)
        fail(where("monte_carlo.max_realizations"), "monte_carlo.max_realizations",
             std::to_string(mc.max_realizations),
             "no target to stop at: set monte_carlo.target_strength_half_width and/or "
             "target_modulus_half_width");
    if (targets && mc.max_realizations == 0)
        fail(where(mc.target_strength_half_width > 0 ? "monte_carlo.target_strength_half_width"
                                                     : "monte_carlo.target_modulus_half_width"),
             mc.target_strength_half_width > 0 ? "monte_carlo.target_strength_half_width"
                                               : "monte_carlo.target_modulus_half_width",
             "", "a target needs monte_carlo.max_realizations > 0, the most a cell may run");
    if (targets && mc.realizations < 5)
        fail(where("monte_carlo.realizations"), "monte_carlo.realizations",
             std::to_string(mc.realizations),
             "the first checkpoint needs at least 5 realizations: fewer failures have no interval "
             "to judge");
    for (std::size_t i = 0; i < mc.controls.size(); ++i)
        for (std::size_t j = 0; j < i; ++j)
            if (mc.controls[i] == mc.controls[j])
                fail(where("monte_carlo.controls"), "monte_carlo.controls",
                     "\"" + mc.controls[i] + "\"",
                     "listed twice: a statistic regressed on twice explains nothing more");
    // A low fidelity must crush the same fields: it may change how a crush is computed, not
    // which field or particle it is, nor how the realizations are counted or written.
    for (const auto& entry : mc.low_fidelity) {
        const auto eq = entry.find('=');
        const std::string key = entry.substr(0, eq);
        static const char* allowed[] = {"specimen.", "contact.", "bond.", "motion.", "loading."};
        const auto keys = schema_keys();
        const bool known = std::find(keys.begin(), keys.end(), key) != keys.end();
        if (eq == std::string::npos || eq == 0 || eq + 1 == entry.size())
            fail(where("monte_carlo.low_fidelity"), "monte_carlo.low_fidelity", "\"" + entry + "\"",
                 "not \"key=value\"");
        else if (!known)
            fail(where("monte_carlo.low_fidelity"), "monte_carlo.low_fidelity", "\"" + entry + "\"",
                 fmt::format("'{}' is no study key", key));
        else if (key == "specimen.diameters_mm" || key == "specimen.packing_seed" ||
                 std::none_of(std::begin(allowed), std::end(allowed),
                              [&](const char* p) { return key.rfind(p, 0) == 0; }))
            fail(where("monte_carlo.low_fidelity"), "monte_carlo.low_fidelity", "\"" + entry + "\"",
                 fmt::format("'{}' would change the fields, the particles or the realizations; "
                             "a low fidelity may set [specimen] (but the diameters and the "
                             "packing seed), [contact], [bond], [motion] and [loading] keys",
                             key));
    }
    for (double r : s.output.vtk_realizations)
        if (r != std::floor(r))
            fail(where("output.vtk_realizations"), "output.vtk_realizations", format_real(r),
                 "not a realization index (a whole number)");
    const auto& sp = s.specimen;
    if (sp.radius_min_mm > sp.radius_max_mm)
        fail(where("specimen.radius_min_mm"), "specimen.radius_min_mm",
             format_real(sp.radius_min_mm),
             fmt::format("larger than specimen.radius_max_mm = {}", format_real(sp.radius_max_mm)));
    for (double d : sp.diameters_mm) {
        if (d > sp.side_mm)
            fail(where("specimen.diameters_mm"), "specimen.diameters_mm", format_real(d),
                 fmt::format("a particle of this diameter does not fit in the mother cube "
                             "(specimen.side_mm = {})",
                             format_real(sp.side_mm)));
        if (d < 2 * sp.radius_max_mm)
            fail(where("specimen.diameters_mm"), "specimen.diameters_mm", format_real(d),
                 fmt::format("smaller than one ball (2 * specimen.radius_max_mm = {})",
                             format_real(2 * sp.radius_max_mm)));
    }
    // Mean ball volume for radii uniform in [a, b]: (4/3) pi (b^4 - a^4) / (4 (b - a)).
    const double a = sp.radius_min_mm, b = sp.radius_max_mm;
    const double mean_r3 = (b > a) ? (std::pow(b, 4) - std::pow(a, 4)) / (4 * (b - a)) : a * a * a;
    const double solid = sp.ball_count * (4.0 / 3.0) * M_PI * mean_r3 / std::pow(sp.side_mm, 3);
    if (solid < 0.50)
        fail(where("specimen.side_mm"), "specimen.side_mm", format_real(sp.side_mm),
             fmt::format(
                 "{} balls of these radii would fill only {:.2g} of the cube; a dense random "
                 "packing "
                 "fills 0.55-0.66 (give a side of about {:.3g} mm for this ball count, or raise "
                 "specimen.ball_count)",
                 sp.ball_count, solid, sp.side_mm * std::cbrt(solid / 0.66)));
    if (solid > 0.70)
        fail(where("specimen.ball_count"), "specimen.ball_count", fmt::format("{}", sp.ball_count),
             fmt::format("{} balls of these radii would fill {:.2f} of the cube; a random packing "
                         "cannot exceed about 0.64-0.70",
                         sp.ball_count, solid));
    if (s.field.pointwise_variance_error < s.field.variance_error)
        fail(where("field.pointwise_variance_error"), "field.pointwise_variance_error",
             format_real(s.field.pointwise_variance_error),
             fmt::format("smaller than field.variance_error = {} (the worst point cannot beat the "
                         "mean)",
                         format_real(s.field.variance_error)));
    for (const auto& owner : section_owners())
        if (owner.check) owner.check(s, where);
}

}  // namespace rftdem::uq::schema_detail
