// The [calibration] section (section.hpp): its keys in the study schema and its checks.
#include "calibration/section.hpp"

#include <fmt/format.h>

#include <cmath>
#include <set>

#include "uq/study/keys.hpp"
#include "uq/study/schema.hpp"

namespace rftdem::calibration {

namespace {
constexpr const char* kName = "calibration";
using namespace uq::schema_detail;
using uq::get_numeric;
using uq::lsq_modulus_half_width;
using uq::split_tied_keys;
using uq::Study;

std::vector<Entry> entries() {
    std::vector<Entry> e;
    e.push_back(real("calibration.target_strength_mpa",
                     [](Study& x) -> double& { return section(x).target_strength_mpa; }, "MPa",
                     "target characteristic strength sigma_c (at most 10 GPa, above any mineral's)",
                     {0, 1e4, true, false}));
    e.push_back(real("calibration.target_weibull_modulus",
                     [](Study& x) -> double& { return section(x).target_weibull_modulus; }, "-",
                     "target Weibull modulus m (at most 1000)", {0, 1e3, true, false}));
    e.push_back(
        text("calibration.route", [](Study& x) -> std::string& { return section(x).route; },
             "similarity: search the one scatter variable for m, then scale all moduli and "
             "strengths (and the plate velocity by the square root) for sigma_c; strengths: "
             "NLopt over all variables, moduli kept",
             {"similarity", "strengths"}));
    e.push_back(text_list(
        "calibration.parameters",
        [](Study& x) -> std::vector<std::string>& { return section(x).parameters; },
        "real-valued keys the calibration varies; \"a+b\" ties b to a (b moves by "
        "the same factor), bounds in a's unit",
        {}, 1));
    e.push_back(real_list(
        "calibration.lower", [](Study& x) -> std::vector<double>& { return section(x).lower; },
        "as key", "lower bounds, one per parameter", {-inf, inf}, 1));
    e.push_back(real_list(
        "calibration.upper", [](Study& x) -> std::vector<double>& { return section(x).upper; },
        "as key", "upper bounds, one per parameter", {-inf, inf}, 1));
    e.push_back(real_list(
        "calibration.stage_realizations",
        [](Study& x) -> std::vector<double>& { return section(x).stage_realizations; }, "-",
        "realizations per evaluation, stage by stage (non-decreasing integers; the "
        "search moves on when the target is inside the stage's intervals)",
        {5, 1.0e7}, 1));
    e.push_back(text("calibration.algorithm",
                     [](Study& x) -> std::string& { return section(x).algorithm; },
                     "NLopt derivative-free algorithm",
                     {"LN_BOBYQA", "LN_COBYLA", "LN_NELDERMEAD", "LN_SBPLX"}));
    e.push_back(
        integer<std::int64_t>("calibration.max_evaluations",
                              [](Study& x) -> std::int64_t& { return section(x).max_evaluations; },
                              "-", "objective evaluations (each a Monte Carlo run)", {1, 1.0e5}));
    e.push_back(real(
        "calibration.tolerance", [](Study& x) -> double& { return section(x).tolerance; }, "-",
        "largest accepted relative misfit of sigma_c and m (refused if finer than "
        "the last stage can resolve)",
        fraction_open));
    e.push_back(integer<std::int64_t>(
        "calibration.validation_realizations",
        [](Study& x) -> std::int64_t& { return section(x).validation_realizations; }, "-",
        "realizations of the validation run on fresh seeds (0: none)", {0, 1.0e7}));
    e.push_back(text(
        "calibration.output", [](Study& x) -> std::string& { return section(x).output; },
        "calibrated study file, relative to this one (default: <stem>-calibrated.toml)"));
    e.push_back(text(
        "calibration.work_dir", [](Study& x) -> std::string& { return section(x).work_dir; },
        "folder of the evaluations' results files and the history, relative to this file "
        "(default: <stem>-calibration)"));
    return e;
}

void check(const Study& s, const std::function<std::string(const std::string&)>& where) {
    const auto& c = section(s);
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

void declare_section() { uq::schema_detail::declare_section({kName, &entries, &check}); }

const CalibrationSection& section(const uq::Study& study) {
    return uq::schema_detail::section_slot<CalibrationSection>(study, kName);
}

CalibrationSection& section(uq::Study& study) {
    return uq::schema_detail::section_slot<CalibrationSection>(study, kName);
}

void clear_section(uq::Study& study) { study.sections.erase(kName); }

}  // namespace rftdem::calibration
