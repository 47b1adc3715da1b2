// Study-file parsing and validation. toml++ is confined to this translation unit.
#include "uq/study/study.hpp"
#include "uq/stats/control_variate.hpp"

#include "dem/bond_law.hpp"
#include "field/kernel.hpp"
#include "field/sampler.hpp"
#include "uq/study/paths.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <fstream>
#include <functional>
#include <limits>
#include <map>
#include <set>
#include <sstream>

#define TOML_EXCEPTIONS 1
#include <toml++/toml.h>

namespace rftdem::uq {
namespace {

using Value = std::variant<double, std::int64_t, bool, std::string, std::vector<double>,
                           std::vector<std::string>>;

enum class Kind { real, integer, boolean, text, real_list, text_list, real_or_triple };

constexpr double inf = std::numeric_limits<double>::infinity();

struct Range {
    double min = -inf, max = inf;
    bool min_open = false, max_open = false;
    bool contains(double v) const {
        if (!std::isfinite(v)) return false;
        if (min_open ? !(v > min) : !(v >= min)) return false;
        if (max_open ? !(v < max) : !(v <= max)) return false;
        return true;
    }
    std::string describe() const {
        std::string lo =
            std::isfinite(min) ? fmt::format("{}{}", min_open ? "(" : "[", min) : "(-inf";
        std::string hi =
            std::isfinite(max) ? fmt::format("{}{}", max, max_open ? ")" : "]") : "inf)";
        return lo + ", " + hi;
    }
};

struct Entry {
    std::string key;  // section.name
    Kind kind;
    std::string unit;
    std::string meaning;
    Range range;
    std::vector<std::string> choices;  // allowed strings (empty: any)
    std::function<Value(const Study&)> get;
    std::function<void(Study&, const Value&)> set;
    std::size_t min_items = 0;  // lists
};

// Field accessors for the schema table.
template <class T>
using Member = std::function<T&(Study&)>;

Entry real(std::string key, std::function<double&(Study&)> ref, std::string unit,
           std::string meaning, Range range) {
    Entry e{std::move(key), Kind::real, std::move(unit), std::move(meaning), range, {}, {}, {}};
    e.get = [ref](const Study& s) { return Value{ref(const_cast<Study&>(s))}; };
    e.set = [ref](Study& s, const Value& v) { ref(s) = std::get<double>(v); };
    return e;
}
template <class Int>
Entry integer(std::string key, std::function<Int&(Study&)> ref, std::string unit,
              std::string meaning, Range range) {
    Entry e{std::move(key), Kind::integer, std::move(unit), std::move(meaning), range, {}, {}, {}};
    e.get = [ref](const Study& s) {
        return Value{static_cast<std::int64_t>(ref(const_cast<Study&>(s)))};
    };
    e.set = [ref](Study& s, const Value& v) {
        ref(s) = static_cast<Int>(std::get<std::int64_t>(v));
    };
    return e;
}
Entry boolean(std::string key, std::function<bool&(Study&)> ref, std::string meaning) {
    Entry e{std::move(key), Kind::boolean, "-", std::move(meaning), {}, {}, {}, {}};
    e.get = [ref](const Study& s) { return Value{ref(const_cast<Study&>(s))}; };
    e.set = [ref](Study& s, const Value& v) { ref(s) = std::get<bool>(v); };
    return e;
}
Entry text(std::string key, std::function<std::string&(Study&)> ref, std::string meaning,
           std::vector<std::string> choices = {}) {
    Entry e{std::move(key), Kind::text, "-", std::move(meaning), {}, std::move(choices), {}, {}};
    e.get = [ref](const Study& s) { return Value{ref(const_cast<Study&>(s))}; };
    e.set = [ref](Study& s, const Value& v) { ref(s) = std::get<std::string>(v); };
    return e;
}
Entry real_list(std::string key, std::function<std::vector<double>&(Study&)> ref, std::string unit,
                std::string meaning, Range range, std::size_t min_items) {
    Entry e{
        std::move(key), Kind::real_list, std::move(unit), std::move(meaning), range, {}, {}, {}};
    e.min_items = min_items;
    e.get = [ref](const Study& s) { return Value{ref(const_cast<Study&>(s))}; };
    e.set = [ref](Study& s, const Value& v) { ref(s) = std::get<std::vector<double>>(v); };
    return e;
}
Entry text_list(std::string key, std::function<std::vector<std::string>&(Study&)> ref,
                std::string meaning, std::vector<std::string> choices, std::size_t min_items) {
    Entry e{
        std::move(key), Kind::text_list, "-", std::move(meaning), {}, std::move(choices), {}, {}};
    e.min_items = min_items;
    e.get = [ref](const Study& s) { return Value{ref(const_cast<Study&>(s))}; };
    e.set = [ref](Study& s, const Value& v) { ref(s) = std::get<std::vector<std::string>>(v); };
    return e;
}

constexpr Range positive{0, inf, true, false};
constexpr Range non_negative{0, inf, false, false};
constexpr Range fraction_open{0, 1, true, true};
constexpr Range unit_interval{0, 1, false, false};

const std::vector<std::string> kPropertyNames{"modulus", "tensile_strength", "cohesion",
                                              "friction_angle"};

// True if the bond law `law` reads the bond key `key` ("bond.<name>").
bool law_reads(const dem::BondLawEntry& law, const std::string& key) {
    const std::string name = key.substr(5);
    const auto& own = law.settings();
    return std::find(law.parameters.begin(), law.parameters.end(), name) != law.parameters.end() ||
           std::any_of(own.begin(), own.end(),
                       [&](const dem::LawSetting& d) { return d.key == name; });
}

const std::vector<Entry>& schema() {
    static const std::vector<Entry> entries = [] {
        std::vector<Entry> s;
        // [study]
        s.push_back(text(
            "study.name", [](Study& x) -> std::string& { return x.study.name; },
            "label for tables and plots (default: the file's stem)"));
        s.push_back(text(
            "study.output", [](Study& x) -> std::string& { return x.study.output; },
            "HDF5 results file, relative to the study file (default: <stem>.h5)"));
        s.push_back(integer<std::uint64_t>(
            "study.seed", [](Study& x) -> std::uint64_t& { return x.study.seed; }, "-",
            "study seed; realization i draws from the stream (seed, i)", {0, 9.0e15}));
        s.push_back(text(
            "study.base", [](Study& x) -> std::string& { return x.study.base; },
            "base study file (relative to this one): this file starts from its keys and "
            "overrides some; study.name, study.output and study.reuse are not inherited, "
            "[[sweep]] tables only when this file has none"));
        s.push_back(text_list(
            "study.reuse", [](Study& x) -> std::vector<std::string>& { return x.study.reuse; },
            "results files (relative to the study file) whose crushes of the same cell (same "
            "parameters, field, seed and size) are copied instead of run again",
            {}, 0));
        // [specimen]
        s.push_back(real(
            "specimen.side_mm", [](Study& x) -> double& { return x.specimen.side_mm; }, "mm",
            "side of the mother cube", positive));
        s.push_back(integer<std::int64_t>(
            "specimen.ball_count", [](Study& x) -> std::int64_t& { return x.specimen.ball_count; },
            "-", "balls in the mother cube", {8, 5.0e6}));
        s.push_back(real(
            "specimen.radius_min_mm", [](Study& x) -> double& { return x.specimen.radius_min_mm; },
            "mm", "smallest ball radius", positive));
        s.push_back(real(
            "specimen.radius_max_mm", [](Study& x) -> double& { return x.specimen.radius_max_mm; },
            "mm", "largest ball radius (radii uniform in [min, max])", positive));
        s.push_back(integer<std::uint64_t>(
            "specimen.packing_seed",
            [](Study& x) -> std::uint64_t& { return x.specimen.packing_seed; }, "-",
            "seed of the mother-cube packing", {0, 9.0e15}));
        s.push_back(
            real("specimen.bond_gap_ratio",
                 [](Study& x) -> double& { return x.specimen.bond_gap_ratio; }, "-",
                 "bond pairs whose gap is below this fraction of R_A + R_B (0: the touching and "
                 "overlapping pairs, as PFC bonds them)",
                 {0, 0.5, false, false}));
        s.push_back(real_list(
            "specimen.diameters_mm",
            [](Study& x) -> std::vector<double>& { return x.specimen.diameters_mm; }, "mm",
            "particle diameters carved from the cube (a sweep axis)", positive, 1));
        s.push_back(text(
            "specimen.cache_dir", [](Study& x) -> std::string& { return x.specimen.cache_dir; },
            "packing cache folder (default: $XDG_CACHE_HOME/rftdem or ~/.cache/rftdem)"));
        // [contact]
        s.push_back(real(
            "contact.modulus_pa", [](Study& x) -> double& { return x.contact.modulus_pa; }, "Pa",
            "ball effective modulus E", positive));
        s.push_back(real(
            "contact.stiffness_ratio",
            [](Study& x) -> double& { return x.contact.stiffness_ratio; }, "-",
            "ball normal/shear stiffness ratio k_r", positive));
        s.push_back(real(
            "contact.friction_coefficient",
            [](Study& x) -> double& { return x.contact.friction_coefficient; }, "-",
            "ball friction coefficient mu", non_negative));
        s.push_back(real(
            "contact.density_kg_m3", [](Study& x) -> double& { return x.contact.density_kg_m3; },
            "kg/m^3", "ball density", positive));
        // [bond]
        s.push_back(real(
            "bond.modulus_pa", [](Study& x) -> double& { return x.bond.modulus_pa; }, "Pa",
            "mean bond effective modulus E_bar", positive));
        s.push_back(real(
            "bond.tensile_strength_pa",
            [](Study& x) -> double& { return x.bond.tensile_strength_pa; }, "Pa",
            "mean bond tensile strength sigma_c", positive));
        s.push_back(real(
            "bond.cohesion_pa", [](Study& x) -> double& { return x.bond.cohesion_pa; }, "Pa",
            "mean bond cohesion c", positive));
        s.push_back(real("bond.friction_angle_deg",
                         [](Study& x) -> double& { return x.bond.friction_angle_deg; }, "deg",
                         "mean bond friction angle phi", {0, 90, false, true}));
        s.push_back(real(
            "bond.stiffness_ratio", [](Study& x) -> double& { return x.bond.stiffness_ratio; }, "-",
            "bond normal/shear stiffness ratio", positive));
        s.push_back(real("bond.radius_multiplier",
                         [](Study& x) -> double& { return x.bond.radius_multiplier; }, "-",
                         "bond radius = multiplier * min(R_A, R_B)", {0, 1, true, false}));
        s.push_back(real(
            "bond.moment_contribution",
            [](Study& x) -> double& { return x.bond.moment_contribution; }, "-",
            "moment contribution factor beta_bar in the bond stresses", unit_interval));
        {
            std::string laws = "bond law (docs/model.md 2)";  // each law describes itself
            for (const auto& law : dem::bond_laws())
                laws += std::string(&law == &dem::bond_laws().front() ? ": " : "; ") + law.name +
                        ", " + law.description;
            s.push_back(text(
                "bond.law", [](Study& x) -> std::string& { return x.bond.law; }, laws,
                dem::bond_law_names()));
        }
        // The laws' own settings, as each law declares them (dem/<law>.cpp).
        for (const auto& law : dem::bond_laws()) {
            for (const dem::LawSetting& d : law.settings()) {
                const std::string key = "bond." + d.key;
                if (std::any_of(s.begin(), s.end(), [&](const Entry& e) { return e.key == key; }))
                    continue;  // declared by an earlier law as well
                const std::string name = d.key;
                Entry e{key,
                        d.choices.empty() ? Kind::real : Kind::text,
                        d.unit,
                        d.meaning,
                        Range{d.min, d.max},
                        d.choices,
                        {},
                        {}};
                const double fallback = d.choices.empty() ? d.default_value : 0.0;
                const std::vector<std::string> choices = d.choices;
                e.get = [name, fallback, choices](const Study& x) -> Value {
                    const auto it = x.bond.law_settings.find(name);
                    const double v = it == x.bond.law_settings.end() ? fallback : it->second;
                    if (choices.empty()) return v;
                    return choices.at(static_cast<std::size_t>(v));
                };
                e.set = [name, choices](Study& x, const Value& v) {
                    if (choices.empty()) {
                        x.bond.law_settings[name] = std::get<double>(v);
                        return;
                    }
                    const auto& text = std::get<std::string>(v);
                    const auto at = std::find(choices.begin(), choices.end(), text);
                    x.bond.law_settings[name] = static_cast<double>(at - choices.begin());
                };
                s.push_back(std::move(e));
            }
        }
        // [motion]
        s.push_back(real("motion.local_damping",
                         [](Study& x) -> double& { return x.motion.local_damping; }, "-",
                         "local non-viscous damping coefficient", {0, 1, false, true}));
        s.push_back(real("motion.time_step_safety",
                         [](Study& x) -> double& { return x.motion.time_step_safety; }, "-",
                         "time step = safety * critical estimate (per ball sqrt(m/K) and "
                         "sqrt(I/K_r)); the velocity Verlet limit lies near 1.4 of it on a "
                         "regular lattice and near 2 on the packing: a run beyond it stops as "
                         "unstable",
                         {0, 2, true, false}));
        s.push_back(real("motion.rotational_inertia_scale",
                         [](Study& x) -> double& { return x.motion.rotational_inertia_scale; }, "-",
                         "each ball's moment of inertia = scale * 2/5 m R^2: above 1 it "
                         "lengthens the time step where the bonds' rotational springs set it "
                         "(statics unchanged; its bias is measured in README \"Accuracy and "
                         "cost\")",
                         {1, 1000, false, false}));
        // [loading]
        s.push_back(real("loading.plate_velocity_m_per_s",
                         [](Study& x) -> double& { return x.loading.plate_velocity_m_per_s; },
                         "m/s", "top plate velocity (quasi-static check: halve it)",
                         {0, 100, true, false}));
        s.push_back(real("loading.elastic_speedup",
                         [](Study& x) -> double& { return x.loading.elastic_speedup; }, "-",
                         "the plate this many times faster until the first bond breaks, then at "
                         "plate_velocity (1: one speed; docs/accuracy.md measures its bias)",
                         {1, 100, false, false}));
        s.push_back(boolean(
            "loading.constant_strain_rate",
            [](Study& x) -> bool& { return x.loading.constant_strain_rate; },
            "true: the plate speed of a particle of d is plate_velocity * d / "
            "reference_diameter_mm "
            "(the same strain rate at every size); false: the same speed"));
        s.push_back(boolean(
            "loading.random_orientation",
            [](Study& x) -> bool& { return x.loading.random_orientation; },
            "true (default): each realization loads the particle along its own uniformly "
            "random direction (the same for every size); false: along the cube's z axis"));
        s.push_back(
            real("loading.reference_diameter_mm",
                 [](Study& x) -> double& { return x.loading.reference_diameter_mm; }, "mm",
                 "the size whose plate speed is plate_velocity_m_per_s under constant_strain_rate "
                 "(a grain size: 1 um to 1 m)",
                 {1e-3, 1e3}));
        s.push_back(real(
            "loading.failure_drop_fraction",
            [](Study& x) -> double& { return x.loading.failure_drop_fraction; }, "-",
            "failure when the force falls below this fraction of its running maximum",
            fraction_open));
        s.push_back(real("loading.max_displacement_ratio",
                         [](Study& x) -> double& { return x.loading.max_displacement_ratio; }, "-",
                         "stop when the plate has moved this fraction of d", {0, 1, true, true}));
        s.push_back(integer<std::int64_t>(
            "loading.max_steps", [](Study& x) -> std::int64_t& { return x.loading.max_steps; }, "-",
            "step limit per crush", {1, 1.0e12}));
        s.push_back(
            integer<std::int64_t>("loading.curve_samples",
                                  [](Study& x) -> std::int64_t& { return x.loading.curve_samples; },
                                  "-", "points kept of the force-displacement curve", {2, 1.0e6}));
        // [field]
        s.push_back(real("field.cov", [](Study& x) -> double& { return x.field.cov; }, "-",
                         "coefficient of variation of the bond properties (0: homogeneous)",
                         {0, 10, false, false}));
        {
            Entry e{"field.sof_m",
                    Kind::real_or_triple,
                    "m",
                    "scale of fluctuation: one value (isotropic) or [x, y, z]",
                    positive,
                    {},
                    {},
                    {}};
            e.get = [](const Study& x) {
                return Value{std::vector<double>(x.field.sof_m.begin(), x.field.sof_m.end())};
            };
            e.set = [](Study& x, const Value& v) {
                if (auto d = std::get_if<double>(&v)) {
                    x.field.sof_m = {*d, *d, *d};
                } else {
                    const auto& l = std::get<std::vector<double>>(v);
                    x.field.sof_m = {l.at(0), l.at(1), l.at(2)};
                }
            };
            s.push_back(std::move(e));
        }
        s.push_back(text(
            "field.kernel", [](Study& x) -> std::string& { return x.field.kernel; },
            "correlation kernel (docs/model.md 4; triangular_separable: the product "
            "form, positive definite in 3-D)",
            field::kernel_names()));  // the kernels' own list
        s.push_back(text(
            "field.method", [](Study& x) -> std::string& { return x.field.method; },
            "field method (field/README.md): auto picks the cheapest that meets the error targets",
            field::sampler_names()));  // the methods' own list, "auto" first
        s.push_back(real("field.variance_error",
                         [](Study& x) -> double& { return x.field.variance_error; }, "-",
                         "target mean variance error of the field", {0, 1, true, true}));
        s.push_back(real("field.pointwise_variance_error",
                         [](Study& x) -> double& { return x.field.pointwise_variance_error; }, "-",
                         "target worst-point variance error of the field", {0, 1, true, true}));
        s.push_back(text_list(
            "field.properties",
            [](Study& x) -> std::vector<std::string>& { return x.field.properties; },
            "bond properties the field drives, each its mean x the field's coefficient (default: "
            "all four, the source study's model; docs/model.md 4, docs/readings.md)",
            kPropertyNames, 1));
        s.push_back(boolean(
            "field.independent", [](Study& x) -> bool& { return x.field.independent; },
            "a field of its own per property (streams in the order modulus, tensile_strength, "
            "cohesion, friction_angle; default: one shared field)"));
        s.push_back(text(
            "field.bond_averaging", [](Study& x) -> std::string& { return x.field.bond_averaging; },
            "bond coefficient from its two balls", {"arithmetic", "harmonic", "minimum"}));
        s.push_back(real("field.friction_angle_max_deg",
                         [](Study& x) -> double& { return x.field.friction_angle_max_deg; }, "deg",
                         "upper bound of the random bond friction angle", {0, 90, true, true}));
        // [monte_carlo]
        s.push_back(integer<std::int64_t>(
            "monte_carlo.realizations",
            [](Study& x) -> std::int64_t& { return x.monte_carlo.realizations; }, "-",
            "realizations per sweep point and size (with max_realizations: the first checkpoint)",
            {1, 1.0e7}));
        s.push_back(integer<std::int64_t>(
            "monte_carlo.max_realizations",
            [](Study& x) -> std::int64_t& { return x.monte_carlo.max_realizations; }, "-",
            "0: exactly `realizations`; > 0: a cell grows through checkpoints (x1.5 each) up to "
            "this many "
            "until its interval targets are met",
            {0, 1.0e7}));
        s.push_back(
            real("monte_carlo.target_strength_half_width",
                 [](Study& x) -> double& { return x.monte_carlo.target_strength_half_width; }, "-",
                 "stop a cell once its sigma_c interval's half-width / sigma_c is at most this (0: "
                 "no target)",
                 {0, 1, false, true}));
        s.push_back(
            real("monte_carlo.target_modulus_half_width",
                 [](Study& x) -> double& { return x.monte_carlo.target_modulus_half_width; }, "-",
                 "stop a cell once its m interval's half-width / m is at most this (0: no target)",
                 {0, 1, false, true}));
        s.push_back(boolean(
            "monte_carlo.independent_streams",
            [](Study& x) -> bool& { return x.monte_carlo.independent_streams; },
            "fresh random streams per sweep point (default: paired)"));
        s.push_back(integer<std::int64_t>(
            "monte_carlo.threads", [](Study& x) -> std::int64_t& { return x.monte_carlo.threads; },
            "-", "worker threads (0: all cores)", {0, 1024}));
        s.push_back(integer<std::int64_t>(
            "monte_carlo.bootstrap_resamples",
            [](Study& x) -> std::int64_t& { return x.monte_carlo.bootstrap_resamples; }, "-",
            "bootstrap resamples for confidence intervals", {10, 1.0e7}));
        s.push_back(real(
            "monte_carlo.confidence", [](Study& x) -> double& { return x.monte_carlo.confidence; },
            "-", "confidence level of the intervals", fraction_open));
        s.push_back(text("monte_carlo.estimator",
                         [](Study& x) -> std::string& { return x.monte_carlo.estimator; },
                         "plain: Weibull fits of the crushes; control_variate: also the moment "
                         "estimate by regression "
                         "on field statistics of many cheap field draws (docs/model.md 5.3)",
                         {"plain", "control_variate"}));
        s.push_back(integer<std::int64_t>(
            "monte_carlo.field_draws",
            [](Study& x) -> std::int64_t& { return x.monte_carlo.field_draws; }, "-",
            "field draws per cell for the control variate (statistics only, no crush)",
            {10, 1.0e7}));
        s.push_back(text_list(
            "monte_carlo.controls",
            [](Study& x) -> std::vector<std::string>& { return x.monte_carlo.controls; },
            "field statistics the control variate regresses ln(sigma) on",
            control_statistic_names(), 1));
        s.push_back(
            real("monte_carlo.control_min_r2",
                 [](Study& x) -> double& { return x.monte_carlo.control_min_r2; }, "-",
                 "adjusted R^2 below which the control variate falls back to the plain estimate",
                 {0, 1, false, true}));
        // [output]
        s.push_back(boolean(
            "output.curves", [](Study& x) -> bool& { return x.output.curves; },
            "store force-displacement curves"));
        s.push_back(boolean(
            "output.breaks", [](Study& x) -> bool& { return x.output.breaks; },
            "store every bond break (step, time, plate displacement, position, mode, "
            "coefficient)"));
        s.push_back(boolean(
            "output.vtk", [](Study& x) -> bool& { return x.output.vtk; },
            "write ParaView (VTK) files of balls, bonds and plates for the realizations of "
            "output.vtk_realizations"));
        s.push_back(real_list(
            "output.vtk_realizations",
            [](Study& x) -> std::vector<double>& { return x.output.vtk_realizations; }, "-",
            "the realizations of each cell written for ParaView (indices)", {0, 1e9, false, false},
            1));
        s.push_back(text(
            "output.vtk_select", [](Study& x) -> std::string& { return x.output.vtk_select; },
            "which realizations are written for ParaView: listed (output.vtk_realizations), all, "
            "or failures (every crush that ends in a failure; the others' series are removed)",
            {"listed", "all", "failures"}));
        s.push_back(text(
            "output.vtk_dir", [](Study& x) -> std::string& { return x.output.vtk_dir; },
            "VTK folder (default: <output stem>-vtk)"));
        s.push_back(real_list(
            "output.vtk_ratios",
            [](Study& x) -> std::vector<double>& { return x.output.vtk_ratios; }, "-",
            "ParaView moments at these plate displacements / d", unit_interval, 0));
        s.push_back(real(
            "output.vtk_interval", [](Study& x) -> double& { return x.output.vtk_interval; }, "-",
            "a ParaView moment every this plate displacement / d (0: none)", {0, 1, false, true}));
        s.push_back(boolean(
            "output.vtk_peak", [](Study& x) -> bool& { return x.output.vtk_peak; },
            "a ParaView moment at the peak force"));
        s.push_back(boolean(
            "output.vtk_end", [](Study& x) -> bool& { return x.output.vtk_end; },
            "a ParaView moment at the end: \"failure\" after the force drop, else \"stop\""));
        // [calibration]
        s.push_back(
            real("calibration.target_strength_mpa",
                 [](Study& x) -> double& { return x.calibration.target_strength_mpa; }, "MPa",
                 "target characteristic strength sigma_c (at most 10 GPa, above any mineral's)",
                 {0, 1e4, true, false}));
        s.push_back(real("calibration.target_weibull_modulus",
                         [](Study& x) -> double& { return x.calibration.target_weibull_modulus; },
                         "-", "target Weibull modulus m (at most 1000)", {0, 1e3, true, false}));
        s.push_back(
            text("calibration.route", [](Study& x) -> std::string& { return x.calibration.route; },
                 "similarity: search the one scatter variable for m, then scale all moduli and "
                 "strengths (and the plate velocity by the square root) for sigma_c; strengths: "
                 "NLopt over all variables, moduli kept",
                 {"similarity", "strengths"}));
        s.push_back(text_list(
            "calibration.parameters",
            [](Study& x) -> std::vector<std::string>& { return x.calibration.parameters; },
            "real-valued keys the calibration varies; \"a+b\" ties b to a (b moves by "
            "the same factor), bounds in a's unit",
            {}, 1));
        s.push_back(real_list(
            "calibration.lower",
            [](Study& x) -> std::vector<double>& { return x.calibration.lower; }, "as key",
            "lower bounds, one per parameter", {-inf, inf}, 1));
        s.push_back(real_list(
            "calibration.upper",
            [](Study& x) -> std::vector<double>& { return x.calibration.upper; }, "as key",
            "upper bounds, one per parameter", {-inf, inf}, 1));
        s.push_back(real_list(
            "calibration.stage_realizations",
            [](Study& x) -> std::vector<double>& { return x.calibration.stage_realizations; }, "-",
            "realizations per evaluation, stage by stage (non-decreasing integers; the "
            "search moves on when the target is inside the stage's intervals)",
            {5, 1.0e7}, 1));
        s.push_back(text("calibration.algorithm",
                         [](Study& x) -> std::string& { return x.calibration.algorithm; },
                         "NLopt derivative-free algorithm",
                         {"LN_BOBYQA", "LN_COBYLA", "LN_NELDERMEAD", "LN_SBPLX"}));
        s.push_back(integer<std::int64_t>(
            "calibration.max_evaluations",
            [](Study& x) -> std::int64_t& { return x.calibration.max_evaluations; }, "-",
            "objective evaluations (each a Monte Carlo run)", {1, 1.0e5}));
        s.push_back(real(
            "calibration.tolerance", [](Study& x) -> double& { return x.calibration.tolerance; },
            "-",
            "largest accepted relative misfit of sigma_c and m (refused if finer than "
            "the last stage can resolve)",
            fraction_open));
        s.push_back(integer<std::int64_t>(
            "calibration.validation_realizations",
            [](Study& x) -> std::int64_t& { return x.calibration.validation_realizations; }, "-",
            "realizations of the validation run on fresh seeds (0: none)", {0, 1.0e7}));
        s.push_back(text(
            "calibration.output", [](Study& x) -> std::string& { return x.calibration.output; },
            "calibrated study file, relative to this one (default: <stem>-calibrated.toml)"));
        s.push_back(text(
            "calibration.work_dir", [](Study& x) -> std::string& { return x.calibration.work_dir; },
            "folder of the evaluations' results files and the history, relative to this file "
            "(default: <stem>-calibration)"));
        // Each bond key says which bond laws read it (dem/bond_laws.cpp lists their keys).
        for (Entry& e : s) {
            if (e.key.rfind("bond.", 0) != 0 || e.key == "bond.law") continue;
            std::string readers;
            for (const auto& law : dem::bond_laws())
                if (law_reads(law, e.key))
                    readers += std::string(readers.empty() ? "" : ", ") + law.name;
            e.meaning += " [" + (readers.empty() ? std::string("no law reads it") : readers) + "]";
        }
        return s;
    }();
    return entries;
}

const Entry* find_entry(const std::string& key) {
    for (const auto& e : schema())
        if (e.key == key) return &e;
    return nullptr;
}

std::size_t edit_distance(const std::string& a, const std::string& b) {
    std::vector<std::size_t> prev(b.size() + 1), cur(b.size() + 1);
    for (std::size_t j = 0; j <= b.size(); ++j) prev[j] = j;
    for (std::size_t i = 1; i <= a.size(); ++i) {
        cur[0] = i;
        for (std::size_t j = 1; j <= b.size(); ++j) {
            std::size_t sub = prev[j - 1] + (a[i - 1] == b[j - 1] ? 0 : 1);
            cur[j] = std::min({prev[j] + 1, cur[j - 1] + 1, sub});
        }
        std::swap(prev, cur);
    }
    return prev[b.size()];
}

std::string did_you_mean(const std::string& wrong, const std::vector<std::string>& candidates) {
    if (wrong.size() > 100) return "";  // no key is that long; and the distance would cost seconds
    std::string best;
    std::size_t best_d = std::numeric_limits<std::size_t>::max();
    for (const auto& c : candidates) {
        std::size_t d = 2 * edit_distance(wrong, c);
        // a prefix ("field.sof" for "field.sof_m") is the likelier intent on a tie
        if (c.rfind(wrong, 0) == 0 || wrong.rfind(c, 0) == 0) d -= 1;
        if (d < best_d) best_d = d, best = c;
    }
    best_d = (best_d + 1) / 2;
    std::size_t limit = std::max<std::size_t>(2, wrong.size() / 3);
    if (best_d <= limit) return fmt::format(" (did you mean '{}'?)", best);
    return "";
}

std::vector<std::string> section_names() {
    std::vector<std::string> out;
    for (const auto& e : schema()) {
        std::string sec = e.key.substr(0, e.key.find('.'));
        if (std::find(out.begin(), out.end(), sec) == out.end()) out.push_back(sec);
    }
    out.push_back("sweep");
    return out;
}

// Shortest text that reads back as the same double, always a TOML float
// (exponent form for large and small magnitudes: 7e+08, 5e-05).
std::string format_real(double v) {
    const double mag = std::fabs(v);
    if (std::isfinite(v) && v != 0 && (mag >= 1e6 || mag < 1e-3)) {
        for (int digits = 0; digits <= 17; ++digits) {
            std::string s = fmt::format("{:.{}e}", v, digits);
            if (std::strtod(s.c_str(), nullptr) == v) return s;
        }
    }
    std::string s = fmt::format("{}", v);
    if (s.find_first_of(".eEn") == std::string::npos) s += ".0";
    return s;
}

std::string quote(const std::string& s) {
    std::string out = "\"";
    for (char c : s) {
        if (c == '"' || c == '\\') out += '\\';
        if (c == '\n') {
            out += "\\n";
            continue;
        }
        // TOML basic strings admit no control character but as an escape: written as is, the
        // stored study text would not parse back
        const auto u = static_cast<unsigned char>(c);
        if (u < 0x20 || u == 0x7f) {
            out += fmt::format("\\u{:04X}", u);
            continue;
        }
        out += c;
    }
    return out + "\"";
}

std::string format_value(const Value& v) {
    struct {
        std::string operator()(double d) const { return format_real(d); }
        std::string operator()(std::int64_t i) const { return fmt::format("{}", i); }
        std::string operator()(bool b) const { return b ? "true" : "false"; }
        std::string operator()(const std::string& s) const { return quote(s); }
        std::string operator()(const std::vector<double>& l) const {
            std::string out = "[";
            for (std::size_t i = 0; i < l.size(); ++i) out += (i ? ", " : "") + format_real(l[i]);
            return out + "]";
        }
        std::string operator()(const std::vector<std::string>& l) const {
            std::string out = "[";
            for (std::size_t i = 0; i < l.size(); ++i) out += (i ? ", " : "") + quote(l[i]);
            return out + "]";
        }
    } visitor;
    return std::visit(visitor, v);
}

// Error context: the file name and the line of a node, if known.
struct Context {
    std::string file;
    std::string where(const toml::source_region& src) const {
        if (src.begin.line > 0) return fmt::format("{}:{}", file, src.begin.line);
        return file;
    }
};

// A key as shown in a message: a runaway key (a megabyte of letters) is cut like a value.
std::string shown_key(const std::string& key) {
    return key.size() > 60 ? key.substr(0, 57) + "..." : key;
}

[[noreturn]] void fail(const std::string& where, const std::string& key_in,
                       const std::string& value, const std::string& why) {
    const std::string key = shown_key(key_in);
    if (value.size() > 80) fail(where, key, value.substr(0, 77) + "...", why);
    if (value.empty()) throw StudyError(fmt::format("{}: key '{}': {}", where, key, why));
    throw StudyError(fmt::format("{}: key '{}' = {}: {}", where, key, value, why));
}

std::string node_text(const toml::node& n) {
    std::ostringstream os;
    if (auto s = n.as_string()) return quote(s->get());
    if (auto f = n.as_floating_point()) return format_real(f->get());
    if (auto a = n.as_array()) {
        std::string out = "[";
        for (std::size_t i = 0; i < a->size(); ++i) out += (i ? ", " : "") + node_text(*a->get(i));
        out += "]";
        return out.size() > 60 ? out.substr(0, 57) + "..." : out;
    }
    n.visit([&](auto&& v) { os << v; });
    std::string out = os.str();
    if (out.size() > 60) out = out.substr(0, 57) + "...";
    return out;
}

const char* kind_name(Kind k) {
    switch (k) {
        case Kind::real:
            return "a number";
        case Kind::integer:
            return "an integer";
        case Kind::boolean:
            return "true or false";
        case Kind::text:
            return "a string";
        case Kind::real_list:
            return "a list of numbers";
        case Kind::text_list:
            return "a list of strings";
        case Kind::real_or_triple:
            return "a number or a list of 3 numbers";
    }
    return "?";
}

std::optional<double> as_number(const toml::node& n) {
    if (auto f = n.as_floating_point()) return f->get();
    if (auto i = n.as_integer()) return static_cast<double>(i->get());
    return std::nullopt;
}

void check_range(const Entry& e, double v, const std::string& where, const std::string& shown) {
    if (!e.range.contains(v))
        fail(where, e.key, shown,
             fmt::format("out of range: must be in {}{}", e.range.describe(),
                         e.unit != "-" ? " " + e.unit : ""));
}

void check_choice(const Entry& e, const std::string& s, const std::string& where) {
    if (e.choices.empty()) return;
    if (std::find(e.choices.begin(), e.choices.end(), s) != e.choices.end()) return;
    std::string list;
    for (const auto& c : e.choices) list += (list.empty() ? "" : ", ") + c;
    fail(where, e.key, quote(s),
         fmt::format("unknown value; one of: {}{}", list, did_you_mean(s, e.choices)));
}

Value convert(const Entry& e, const toml::node& n, const std::string& where) {
    const std::string shown = node_text(n);
    auto wrong_type = [&]() -> Value {
        fail(where, e.key, shown, fmt::format("wrong type: expected {}", kind_name(e.kind)));
    };
    switch (e.kind) {
        case Kind::real: {
            auto v = as_number(n);
            if (!v) return wrong_type();
            check_range(e, *v, where, shown);
            return *v;
        }
        case Kind::integer: {
            auto i = n.as_integer();
            if (!i) return wrong_type();
            check_range(e, static_cast<double>(i->get()), where, shown);
            return i->get();
        }
        case Kind::boolean: {
            auto b = n.as_boolean();
            if (!b) return wrong_type();
            return b->get();
        }
        case Kind::text: {
            auto s = n.as_string();
            if (!s) return wrong_type();
            check_choice(e, s->get(), where);
            return s->get();
        }
        case Kind::real_list:
        case Kind::real_or_triple: {
            if (e.kind == Kind::real_or_triple) {
                if (auto v = as_number(n)) {
                    check_range(e, *v, where, shown);
                    return *v;
                }
            }
            auto a = n.as_array();
            if (!a) return wrong_type();
            std::vector<double> out;
            for (const auto& item : *a) {
                auto v = as_number(item);
                if (!v) return wrong_type();
                check_range(e, *v, where, shown);
                out.push_back(*v);
            }
            if (e.kind == Kind::real_or_triple && out.size() != 3)
                fail(where, e.key, shown, "expected one number or a list of exactly 3 ([x, y, z])");
            if (out.size() < e.min_items)
                fail(where, e.key, shown, fmt::format("needs at least {} value(s)", e.min_items));
            return out;
        }
        case Kind::text_list: {
            auto a = n.as_array();
            if (!a) return wrong_type();
            std::vector<std::string> out;
            for (const auto& item : *a) {
                auto s = item.as_string();
                if (!s) return wrong_type();
                check_choice(e, s->get(), where);
                if (std::find(out.begin(), out.end(), s->get()) != out.end())
                    fail(where, e.key, shown, fmt::format("'{}' is listed twice", s->get()));
                out.push_back(s->get());
            }
            if (out.size() < e.min_items)
                fail(where, e.key, shown, fmt::format("needs at least {} value(s)", e.min_items));
            return out;
        }
    }
    return wrong_type();
}

bool is_numeric_scalar(const Entry& e) {
    return e.kind == Kind::real || e.kind == Kind::integer || e.kind == Kind::real_or_triple;
}

std::vector<std::string> numeric_keys() {
    std::vector<std::string> out;
    for (const auto& e : schema())
        if (is_numeric_scalar(e)) out.push_back(e.key);
    return out;
}

// Applies one numeric value to a key with the schema's checks; `where` locates errors.
void set_numeric_at(Study& study, const std::string& key, double value, const std::string& where) {
    const Entry* e = find_entry(key);
    if (!e || !is_numeric_scalar(*e))
        fail(where, key, format_real(value),
             "not a numeric study key" + did_you_mean(key, numeric_keys()));
    const std::string shown = format_real(value);
    check_range(*e, value, where, shown);
    if (e->kind == Kind::integer) {
        if (value != std::floor(value)) fail(where, key, shown, "must be an integer");
        e->set(study, static_cast<std::int64_t>(value));
    } else {
        e->set(study, value);
    }
}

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
    const auto& c = s.calibration;
    if (c.lower.size() != c.parameters.size() || c.upper.size() != c.parameters.size())
        fail(where("calibration.parameters"), "calibration.parameters", "",
             fmt::format("{} parameters but {} lower and {} upper bounds", c.parameters.size(),
                         c.lower.size(), c.upper.size()));
    for (std::size_t i = 0; i < c.parameters.size(); ++i) {
        const auto keys = split_tied_keys(c.parameters[i]);
        for (const auto& key : keys) {
            const Entry* e = find_entry(key);
            if (!e || !is_numeric_scalar(*e) || key.rfind("calibration.", 0) == 0)
                fail(where("calibration.parameters"), "calibration.parameters",
                     quote(c.parameters[i]),
                     fmt::format("'{}' is not a numeric study key{}", key,
                                 did_you_mean(key, numeric_keys())));
            if (e->kind == Kind::integer)
                fail(
                    where("calibration.parameters"), "calibration.parameters",
                    quote(c.parameters[i]),
                    fmt::format(
                        "'{}' is an integer key; a calibration varies real-valued keys only", key));
            if (keys.size() > 1 && !(get_numeric(s, key) > 0))
                fail(where("calibration.parameters"), "calibration.parameters",
                     quote(c.parameters[i]),
                     fmt::format("a tied key must be positive to move by a factor ('{}' = {})", key,
                                 format_real(get_numeric(s, key))));
        }
        if (!(c.lower[i] < c.upper[i]))
            fail(where("calibration.lower"), "calibration.lower", format_real(c.lower[i]),
                 fmt::format("not below calibration.upper = {} for '{}'", format_real(c.upper[i]),
                             c.parameters[i]));
        Study probe = s;
        set_numeric_at(probe, keys.front(), c.lower[i], where("calibration.lower"));
        set_numeric_at(probe, keys.front(), c.upper[i], where("calibration.upper"));
    }
    if (c.route == "similarity") {
        if (c.parameters.size() != 1)
            fail(where("calibration.parameters"), "calibration.parameters", "",
                 fmt::format(
                     "route 'similarity' varies one scatter variable (field.cov or field.sof_m), "
                     "not {}; the strength level is set by the similarity scaling",
                     c.parameters.size()));
        static const std::set<std::string> level{"contact.modulus_pa", "bond.modulus_pa",
                                                 "bond.tensile_strength_pa", "bond.cohesion_pa",
                                                 "loading.plate_velocity_m_per_s"};
        for (const auto& key : split_tied_keys(c.parameters.front()))
            if (level.count(key))
                fail(where("calibration.parameters"), "calibration.parameters",
                     quote(c.parameters.front()),
                     fmt::format(
                         "'{}' is set by the similarity scaling under route 'similarity'; list "
                         "a scatter variable such as field.cov, or use route = \"strengths\"",
                         key));
    }
    double previous = 0;
    for (double n : c.stage_realizations) {
        if (n != std::floor(n) || n < previous)
            fail(where("calibration.stage_realizations"), "calibration.stage_realizations",
                 format_real(n), "stages must be non-decreasing whole numbers of realizations");
        previous = n;
    }
    const double last = c.stage_realizations.back();
    const double resolvable = lsq_modulus_half_width(last);
    if (c.tolerance < resolvable) {
        const double needed = std::ceil(std::pow(1.96 * 0.98 / c.tolerance, 2));
        fail(where("calibration.tolerance"), "calibration.tolerance", format_real(c.tolerance),
             fmt::format(
                 "finer than {:.0f} realizations can resolve: the 95 % interval of the "
                 "least-squares m "
                 "is about +/-{:.0f} % there; raise the last calibration.stage_realizations to "
                 "at least {} or the tolerance to at least {:.2f}",
                 last, 100 * resolvable, needed, resolvable));
    }
}

}  // namespace

std::filesystem::path Study::output_path() const {
    std::filesystem::path out = study.output;
    if (out.is_relative()) out = source.parent_path() / out;
    return out;
}

std::vector<std::filesystem::path> Study::reuse_paths() const {
    std::vector<std::filesystem::path> out;
    for (const auto& r : study.reuse) {
        std::filesystem::path p = r;
        out.push_back(p.is_relative() ? source.parent_path() / p : p);
    }
    return out;
}

std::string SweepPoint::label() const {
    if (assignments.empty()) return "base";
    std::string out;
    for (const auto& [k, v] : assignments)
        out += (out.empty() ? "" : ", ") + k + "=" + format_real(v);
    return out;
}

namespace {
Study load_study_chain(const std::filesystem::path& path,
                       std::vector<std::filesystem::path>& chain);

// A study file's text: a regular file of at most kMaxStudyFileBytes (a FIFO or /dev/zero
// would block or never end).
std::string read_study_text(const std::filesystem::path& path) {
    try {
        return read_text_file(path, kMaxStudyFileBytes, "study file");
    } catch (const StudyError&) {
        throw;
    } catch (const InputError& e) {
        throw StudyError(e.what());
    }
}

// Deepest study.base chain: a study inherits a calibrated set, which may inherit another; a
// chain longer than this is a mistake (and would exhaust the stack).
constexpr std::size_t kMaxBaseDepth = 32;

// Most cells (sweep points x sizes) a study may have: a campaign has about a hundred.
constexpr double kMaxCells = 1e5;

// Reads study.base, if any, and loads that study (recursively) as the starting point.
std::optional<Study> load_base(const toml::table& root, const std::filesystem::path& path,
                               const Context& ctx, std::vector<std::filesystem::path>& chain) {
    const toml::node* node = root.at_path("study.base").node();
    if (!node) return std::nullopt;
    const std::string here = ctx.where(node->source());
    auto text = node->as_string();
    if (!text) fail(here, "study.base", node_text(*node), "wrong type: expected a string");
    if (text->get().empty()) return std::nullopt;
    std::filesystem::path base = text->get();
    if (base.is_relative()) base = path.parent_path() / base;
    std::error_code ec;
    if (!std::filesystem::is_regular_file(base, ec))
        fail(here, "study.base", quote(text->get()),
             fmt::format("base study not found (looked for {})", base.string()));
    const auto canonical = std::filesystem::weakly_canonical(base, ec);
    if (chain.size() >= kMaxBaseDepth)
        fail(here, "study.base", quote(text->get()),
             fmt::format("more than {} study files deep (a study inherits at most {} bases)",
                         kMaxBaseDepth, kMaxBaseDepth - 1));
    for (const auto& seen : chain)
        if (seen == canonical) {
            std::string cycle;
            for (const auto& c : chain) cycle += c.filename().string() + " -> ";
            fail(here, "study.base", quote(text->get()),
                 fmt::format("inheritance cycle: {}{}", cycle, canonical.filename().string()));
        }
    return load_study_chain(base, chain);
}
}  // namespace

Study parse_study_in_chain(const std::string& text_in, const std::filesystem::path& path,
                           std::vector<std::filesystem::path>& chain,
                           const std::vector<std::string>& overrides = {});

Study parse_study(const std::string& text_in, const std::filesystem::path& path,
                  const std::vector<std::string>& overrides) {
    std::vector<std::filesystem::path> chain;
    std::error_code ec;
    if (!path.empty()) chain.push_back(std::filesystem::weakly_canonical(path, ec));
    return parse_study_in_chain(text_in, path, chain, overrides);
}

namespace {
bool is_bare_key(const std::string& k) {
    return !k.empty() && k.size() <= 64 && std::all_of(k.begin(), k.end(), [](unsigned char c) {
        return std::isalnum(c) || c == '_';
    });
}

// Applies "section.key=value" assignments to the parsed file. Each is parsed as a one-key
// TOML document whose source is the assignment itself, so that every later message about the
// key names it.
// Returns, for each key set (and each section created), the assignment that set it: toml++
// does not carry a source region through a moved value, so messages find it here.
std::map<std::string, std::string> apply_overrides(toml::table& root,
                                                   const std::vector<std::string>& overrides) {
    std::map<std::string, std::string> where;
    for (const auto& o : overrides) {
        const std::string label = "--set " + (o.size() > 80 ? o.substr(0, 77) + "..." : o);
        const auto eq = o.find('=');
        auto trim = [](std::string t) {
            const auto a = t.find_first_not_of(" \t"), b = t.find_last_not_of(" \t");
            return a == std::string::npos ? std::string() : t.substr(a, b - a + 1);
        };
        const std::string key = eq == std::string::npos ? trim(o) : trim(o.substr(0, eq));
        if (eq == std::string::npos || key.empty())
            throw StudyError(label + ": expected section.key=value, e.g. --set field.cov=0.5");
        const std::string value = trim(o.substr(eq + 1));
        // one assignment is one line: a line break would start another key, silently
        if (o.find_first_of("\n\r") != std::string::npos)
            throw StudyError(
                fmt::format("{}: key '{}': the value holds a line break; give one --set per key",
                            label, shown_key(key)));
        const auto dot = key.find('.');
        const std::string section = dot == std::string::npos ? std::string() : key.substr(0, dot);
        const std::string name = dot == std::string::npos ? std::string() : key.substr(dot + 1);
        if (!is_bare_key(section) || !is_bare_key(name))
            throw StudyError(fmt::format(
                "{}: key '{}': expected section.key (letters, digits, '_'), e.g. field.cov", label,
                shown_key(key)));
        if (section == "sweep")
            throw StudyError(label +
                             ": sweeps are written in the study file ([[sweep]]), not set from the "
                             "command line");
        if (value.empty())
            throw StudyError(fmt::format("{}: key '{}': no value after '='", label, key));
        toml::table parsed;
        try {
            parsed = toml::parse("[" + section + "]\n" + name + " = " + value + "\n", label);
        } catch (const toml::parse_error&) {
            // A bare word is a string (--set field.kernel=kl); anything else must be TOML.
            if (value.find_first_of("\"'[]{}=#\\\n") != std::string::npos)
                throw StudyError(fmt::format(
                    "{}: key '{}' = {}: not a TOML value (strings in quotes, lists in [ ])", label,
                    key, value.size() > 80 ? value.substr(0, 77) + "..." : value));
            parsed = toml::parse("[" + section + "]\n" + name + " = \"" + value + "\"\n", label);
        }
        toml::node* existing = root.get(section);
        if (existing && !existing->is_table())
            throw StudyError(
                fmt::format("{}: '{}' is not a section in the study file", label, section));
        where[key] = label;
        toml::table& section_table = *parsed.get(section)->as_table();
        if (!existing) {
            where[section] = label;
            root.insert_or_assign(section, std::move(section_table));
            continue;
        }
        toml::table& dest = *existing->as_table();
        section_table.get(name)->visit(
            [&](auto&& node) { dest.insert_or_assign(name, std::move(node)); });
    }
    return where;
}
}  // namespace

Study parse_study_in_chain(const std::string& text_in, const std::filesystem::path& path,
                           std::vector<std::filesystem::path>& chain,
                           const std::vector<std::string>& overrides) {
    Context ctx{path.string()};
    toml::table root;
    try {
        root = toml::parse(text_in, path.string());
    } catch (const toml::parse_error& err) {
        throw StudyError(fmt::format("{}:{}: TOML syntax error: {}", path.string(),
                                     err.source().begin.line, err.description()));
    }
    const auto overridden = apply_overrides(root, overrides);
    auto override_or = [&](const std::string& key, const std::string& fallback) {
        const auto it = overridden.find(key);
        return it == overridden.end() ? fallback : it->second;
    };

    Study study;
    if (auto base = load_base(root, path, ctx, chain)) {
        study = std::move(*base);
        // A base's identity is its own: the name and the results file come from this file.
        study.study.name.clear();
        study.study.output.clear();
        study.study.reuse.clear();
        std::error_code ec;
        study.bases.insert(study.bases.begin(),
                           std::filesystem::weakly_canonical(study.source, ec));
        if (root.get("sweep")) study.sweeps.clear();
    }
    study.source = path;
    std::map<std::string, std::string> located;  // key -> "file:line"
    auto where = [&](const std::string& key) {
        auto it = located.find(key);
        if (it != located.end()) return it->second;
        if (!study.bases.empty())
            return ctx.file + " (value from base " + study.bases.front().string() + ")";
        return ctx.file + " (default value)";
    };

    const auto sections = section_names();
    for (const auto& [sec_key, sec_node] : root) {
        const std::string sec{sec_key.str()};
        const std::string at = override_or(sec, ctx.where(sec_node.source()));
        if (sec == "sweep") continue;
        auto table = sec_node.as_table();
        if (!table) {
            if (std::find(sections.begin(), sections.end(), sec) == sections.end()) {
                // maybe a key written without its section, e.g. cov = 0.3
                std::vector<std::string> bare;
                for (const auto& e : schema()) bare.push_back(e.key.substr(e.key.find('.') + 1));
                std::string hint;
                for (const auto& e : schema())
                    if (e.key.substr(e.key.find('.') + 1) == sec) {
                        hint = fmt::format(" (did you mean '{}' under [{}]?)", sec,
                                           e.key.substr(0, e.key.find('.')));
                        break;
                    }
                fail(at, sec, node_text(sec_node),
                     "unknown top-level key" + (hint.empty() ? did_you_mean(sec, sections) : hint));
            }
            fail(at, sec, node_text(sec_node), fmt::format("expected a table [{}]", sec));
        }
        if (std::find(sections.begin(), sections.end(), sec) == sections.end())
            fail(at, sec, "", "unknown section" + did_you_mean(sec, sections));
        for (const auto& [key_name, node] : *table) {
            const std::string key = sec + "." + std::string(key_name.str());
            const std::string here = override_or(key, ctx.where(node.source()));
            const Entry* e = find_entry(key);
            if (!e) {
                std::vector<std::string> in_section;
                for (const auto& en : schema())
                    if (en.key.rfind(sec + ".", 0) == 0) in_section.push_back(en.key);
                std::string hint = did_you_mean(key, in_section);
                if (hint.empty()) hint = did_you_mean(key, schema_keys());
                fail(here, key, node_text(node), "unknown key" + hint);
            }
            e->set(study, convert(*e, node, here));
            located[key] = here;
        }
    }

    // [[sweep]]: each an axis of the grid.
    if (auto sweep_node = root.get("sweep")) {
        auto arr = sweep_node->as_array();
        if (!arr || !arr->is_array_of_tables())
            fail(ctx.where(sweep_node->source()), "sweep", "",
                 "expected [[sweep]] tables, each with key = \"section.name\" and values = [...]");
        std::set<std::string> seen;
        for (const auto& item : *arr) {
            const auto& t = *item.as_table();
            const std::string here = ctx.where(t.source());
            Sweep sweep;
            for (const auto& [k, n] : t) {
                const std::string name{k.str()};
                const std::string at = ctx.where(n.source());
                if (name == "key") {
                    auto s = n.as_string();
                    if (!s) fail(at, "sweep.key", node_text(n), "wrong type: expected a string");
                    sweep.key = s->get();
                } else if (name == "values") {
                    auto a = n.as_array();
                    if (!a)
                        fail(at, "sweep.values", node_text(n),
                             "wrong type: expected a list of numbers");
                    for (const auto& v : *a) {
                        auto d = as_number(v);
                        if (!d)
                            fail(at, "sweep.values", node_text(n),
                                 "wrong type: expected a list of numbers");
                        sweep.values.push_back(*d);
                    }
                } else {
                    fail(at, "sweep." + name, node_text(n),
                         "unknown key" + did_you_mean(name, {"key", "values"}));
                }
            }
            if (sweep.key.empty())
                fail(here, "sweep.key", "", "missing: which key does this sweep vary?");
            if (sweep.values.empty())
                fail(here, "sweep.values", "", "missing or empty list of values");
            if (sweep.key == "specimen.diameters_mm")
                fail(here, "sweep.key", quote(sweep.key),
                     "particle sizes are already an axis: list them in specimen.diameters_mm");
            if (sweep.key.rfind("specimen.", 0) == 0)
                fail(here, "sweep.key", quote(sweep.key),
                     "the mother cube and the carving are built once per study; a specimen key "
                     "cannot "
                     "be swept (run one study per value, or inherit a base study and override it)");
            if (!seen.insert(sweep.key).second)
                fail(here, "sweep.key", quote(sweep.key), "swept twice");
            for (double v : sweep.values) {
                Study probe = study;
                set_numeric_at(probe, sweep.key, v, here);
                located.try_emplace(sweep.key, here);
                validate_cross(probe, where);
            }
            study.sweeps.push_back(std::move(sweep));
        }
    }

    // The grid is bounded before it is built: a few lines of [[sweep]] can describe more cells
    // than any machine runs (each a Monte Carlo), or than memory holds.
    {
        double cells =
            static_cast<double>(std::max<std::size_t>(1, study.specimen.diameters_mm.size()));
        for (const auto& sw : study.sweeps) cells *= static_cast<double>(sw.values.size());
        if (cells > kMaxCells)
            fail(ctx.file, "sweep", fmt::format("{:.0f} cells", cells),
                 fmt::format("the sweep grid times the sizes has more than the {:.0f} cells a "
                             "study may have; split it into several studies",
                             kMaxCells));
    }
    // Every combination of the grid, not only each axis against the other keys: two axes
    // can together break a rule that each passes alone.
    for (const auto& point :
         study.sweeps.empty() ? std::vector<SweepPoint>{} : sweep_points(study)) {
        auto at = [&](const std::string& key) {
            for (const auto& [k, v] : point.assignments)
                if (k == key) return where(k) + " (sweep point " + point.label() + ")";
            return where(key) + " (sweep point " + point.label() + ")";
        };
        validate_cross(point.study, at);
    }
    const std::string stem = path.stem().string().empty() ? "study" : path.stem().string();
    if (study.study.name.empty()) study.study.name = stem;
    if (study.study.output.empty()) study.study.output = stem + ".h5";
    study.study.base.clear();  // merged: the study is complete without its base
    validate_cross(study, where);
    return study;
}

namespace {
Study load_study_chain(const std::filesystem::path& path,
                       std::vector<std::filesystem::path>& chain) {
    std::error_code ec;
    chain.push_back(std::filesystem::weakly_canonical(path, ec));
    Study s = parse_study_in_chain(read_study_text(path), path, chain);
    chain.pop_back();
    return s;
}
}  // namespace

Study load_study(const std::filesystem::path& path, const std::vector<std::string>& overrides) {
    return parse_study(read_study_text(path), path, overrides);
}

std::string to_toml(const Study& s) {
    std::string out = "# rftdem study, every key written out (defaults filled in)\n";
    std::string section;
    for (const auto& e : schema()) {
        std::string sec = e.key.substr(0, e.key.find('.'));
        if (sec != section) {
            out += fmt::format("\n[{}]\n", sec);
            section = sec;
        }
        Value v = e.get(s);
        if (e.kind == Kind::real_or_triple) {
            const std::vector<double> l =
                std::get<std::vector<double>>(v);  // copy: v is reassigned
            if (l[0] == l[1] && l[1] == l[2]) v = l[0];
        }
        out += fmt::format("{} = {}\n", e.key.substr(e.key.find('.') + 1), format_value(v));
    }
    for (const auto& sw : s.sweeps)
        out += fmt::format("\n[[sweep]]\nkey = {}\nvalues = {}\n", quote(sw.key),
                           format_value(sw.values));
    return out;
}

std::vector<SweepPoint> sweep_points(const Study& study) {
    std::vector<SweepPoint> points;
    std::vector<std::size_t> index(study.sweeps.size(), 0);
    while (true) {
        SweepPoint p;
        p.index = static_cast<int>(points.size());
        p.study = study;
        for (std::size_t a = 0; a < study.sweeps.size(); ++a) {
            const auto& sw = study.sweeps[a];
            p.assignments.emplace_back(sw.key, sw.values[index[a]]);
            set_numeric(p.study, sw.key, sw.values[index[a]]);
        }
        points.push_back(std::move(p));
        // odometer over the axes, last axis fastest
        std::size_t a = study.sweeps.size();
        while (a > 0) {
            --a;
            if (++index[a] < study.sweeps[a].values.size()) break;
            index[a] = 0;
            if (a == 0) return points;
        }
        if (study.sweeps.empty()) return points;
    }
}

void set_numeric(Study& study, const std::string& key, double value) {
    set_numeric_at(study, key, value, study.source.empty() ? "study" : study.source.string());
}

double get_numeric(const Study& study, const std::string& key) {
    const Entry* e = find_entry(key);
    if (!e || !is_numeric_scalar(*e))
        throw StudyError(fmt::format("'{}' is not a numeric study key", key));
    Value v = e->get(study);
    if (auto d = std::get_if<double>(&v)) return *d;
    if (auto i = std::get_if<std::int64_t>(&v)) return static_cast<double>(*i);
    return std::get<std::vector<double>>(v).at(0);
}

bool is_real_key(const std::string& key) {
    const Entry* e = find_entry(key);
    return e && (e->kind == Kind::real || e->kind == Kind::real_or_triple);
}

std::vector<std::string> split_tied_keys(const std::string& variable) {
    std::vector<std::string> out;
    std::size_t start = 0;
    while (true) {
        const std::size_t plus = variable.find('+', start);
        std::string key =
            variable.substr(start, plus == std::string::npos ? std::string::npos : plus - start);
        const auto first = key.find_first_not_of(' ');
        const auto end = key.find_last_not_of(' ');
        out.push_back(first == std::string::npos ? std::string()
                                                 : key.substr(first, end - first + 1));
        if (plus == std::string::npos) return out;
        start = plus + 1;
    }
}

double lsq_modulus_half_width(double n) {
    // 1.96 standard deviations; sd * sqrt(n) measured 0.91 (n = 10) to 1.0 (n = 120) on
    // samples of a Weibull law, 0.98 at n = 60.
    return 1.96 * 0.98 / std::sqrt(std::max(n, 1.0));
}

std::vector<std::string> schema_keys() {
    std::vector<std::string> out;
    for (const auto& e : schema()) out.push_back(e.key);
    return out;
}

std::string schema_markdown() {
    Study defaults;
    defaults.study.name = "<stem>";
    defaults.study.output = "<stem>.h5";
    std::string out =
        "| key | type | unit | default | range | meaning |\n|---|---|---|---|---|---|\n";
    for (const auto& e : schema()) {
        std::string type;
        switch (e.kind) {
            case Kind::real:
                type = "float";
                break;
            case Kind::integer:
                type = "integer";
                break;
            case Kind::boolean:
                type = "bool";
                break;
            case Kind::text:
                type = "string";
                break;
            case Kind::real_list:
                type = "float list";
                break;
            case Kind::text_list:
                type = "string list";
                break;
            case Kind::real_or_triple:
                type = "float or [x,y,z]";
                break;
        }
        std::string range;
        if (!e.choices.empty()) {
            for (const auto& c : e.choices) range += (range.empty() ? "" : ", ") + c;
        } else if (e.kind != Kind::boolean && e.kind != Kind::text && e.kind != Kind::text_list &&
                   (std::isfinite(e.range.min) || std::isfinite(e.range.max))) {
            range = e.range.describe();
        }
        Value v = e.get(defaults);
        if (e.kind == Kind::real_or_triple) {
            const double first = std::get<std::vector<double>>(v)[0];  // copy before reassigning v
            v = first;
        }
        std::string dflt = format_value(v);
        if (auto s = std::get_if<std::string>(&v); s && s->empty()) dflt = "(see meaning)";
        out += fmt::format("| `{}` | {} | {} | `{}` | {} | {} |\n", e.key, type, e.unit, dflt,
                           range.empty() ? "-" : range, e.meaning);
    }
    out +=
        "| `[[sweep]] key` | string | - | - | a numeric key above | one axis of the sweep grid |\n";
    out += "| `[[sweep]] values` | float list | as key | - | the key's range | its values |\n";
    return out;
}

RandomProperties random_properties(const Study& s) {
    RandomProperties r;
    for (const auto& name : s.field.properties) {
        if (name == "modulus")
            r.modulus = true;
        else if (name == "tensile_strength")
            r.tensile_strength = true;
        else if (name == "cohesion")
            r.cohesion = true;
        else if (name == "friction_angle")
            r.friction_angle = true;
        else
            throw std::invalid_argument("unknown random property '" + name + "'");
    }
    return r;
}

}  // namespace rftdem::uq
