// The study file's schema: every key, declared once with its type, unit, default (the
// Study's own member initialisers), range and meaning. The bond law, kernel and field-method
// choices come from their own registries.
#include "uq/study/schema.hpp"

#include "field/kernel.hpp"
#include "field/sampler.hpp"
#include "uq/stats/control_variate.hpp"

namespace rftdem::uq::schema_detail {

namespace {
std::vector<Entry>& mutable_schema() {
    static std::vector<Entry> entries = [] {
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
        s.push_back(text_list(
            "monte_carlo.low_fidelity",
            [](Study& x) -> std::vector<std::string>& { return x.monte_carlo.low_fidelity; },
            "keys (\"key=value\", as --set takes them) that make the low fidelity of "
            "multi-fidelity "
            "Monte Carlo: the same fields crushed more cheaply, run into <output stem>.low.h5 "
            "(docs/model.md 5; empty: none)",
            {}, 0));
        s.push_back(real("monte_carlo.low_fidelity_ratio",
                         [](Study& x) -> double& { return x.monte_carlo.low_fidelity_ratio; }, "-",
                         "low-fidelity realizations per realization of the study",
                         {1, 1000, true, false}));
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

std::vector<SectionOwner>& owners() {
    static std::vector<SectionOwner> list;
    return list;
}
}  // namespace

const std::vector<Entry>& schema() { return mutable_schema(); }

const std::vector<SectionOwner>& section_owners() { return owners(); }

void declare_section(const SectionOwner& owner) {
    for (const auto& o : owners())
        if (o.name == owner.name) return;
    owners().push_back(owner);
    // A study without the section reads its defaults: from a study of its own that holds them
    // (made here, once, so that no later read writes into it).
    auto defaults = std::make_shared<Study>();
    auto& table = mutable_schema();
    for (Entry& e : owner.entries()) {
        const auto inner = e.get;
        (void)inner(*defaults);
        e.get = [inner, defaults, name = owner.name](const Study& s) {
            return s.sections.count(name) ? inner(s) : inner(*defaults);
        };
        table.push_back(std::move(e));
    }
}

}  // namespace rftdem::uq::schema_detail
