#include "calibration/calibrate.hpp"

#include "uq/stats/weibull.hpp"

#include <fmt/format.h>
#include <nlopt.hpp>

#include <algorithm>
#include <cmath>
#include <exception>
#include <stdexcept>

namespace rftdem::calibration {
namespace {

std::string file_of(const uq::Study& s) { return s.source.empty() ? "study" : s.source.string(); }

// A target is met when it lies inside the estimate's interval and the misfit is within the
// tolerance (which the study check keeps no finer than the last stage can resolve).
void judge(Evaluation& e, const CalibrationSection& c) {
    const auto& st = e.statistics;
    e.strength_inside = st.strength_interval.contains(c.target_strength_mpa);
    e.modulus_inside = st.modulus_interval.contains(c.target_weibull_modulus);
    const double es = std::fabs(st.characteristic_strength_mpa / c.target_strength_mpa - 1);
    const double em = std::fabs(st.weibull_modulus / c.target_weibull_modulus - 1);
    e.met = e.strength_inside && e.modulus_inside && es <= c.tolerance && em <= c.tolerance;
}

// Runs evaluations, keeps the history, and reports each on the console.
class Search {
  public:
    Search(const uq::Study& study, const Simulator& simulate, uq::Console* console)
        : study_(study), simulate_(simulate), console_(console) {}

    std::vector<Evaluation> history;

    bool budget_left() const {
        return static_cast<std::int64_t>(history.size()) < section(study_).max_evaluations;
    }

    const Evaluation& evaluate(const std::vector<double>& variables, double scale, int stage) {
        const auto& c = section(study_);
        Evaluation e;
        e.stage = stage;
        e.realizations = static_cast<int>(c.stage_realizations.at(static_cast<std::size_t>(stage)));
        e.variables = variables;
        e.scale = scale;
        uq::Study s = apply_variables(study_, variables, scale);
        s.monte_carlo.realizations = e.realizations;
        e.statistics = simulate_(s, static_cast<int>(history.size()));
        const auto& st = e.statistics;
        e.objective = objective(c, st);
        judge(e, c);
        history.push_back(e);
        if (console_)
            console_->info(describe(history.back(), static_cast<int>(history.size()) - 1));
        return history.back();
    }

    std::string describe(const Evaluation& e, int k) const {
        const auto& st = e.statistics;
        std::string vars;
        for (std::size_t i = 0; i < e.variables.size(); ++i)
            vars += fmt::format("{}{} = {:.4g}", i ? ", " : "", section(study_).parameters[i],
                                e.variables[i]);
        if (section(study_).route == "similarity") vars += fmt::format(", scale = {:.4g}", e.scale);
        return fmt::format(
            "evaluation {} (stage {}, N = {}): {} -> sigma_c = {:.2f} [{:.2f}, {:.2f}] MPa{}, m = "
            "{:.2f} "
            "[{:.2f}, {:.2f}]{} (ML {:.2f}), {:.0f} s{}{}",
            k, e.stage, e.realizations, vars, st.characteristic_strength_mpa,
            st.strength_interval.lower, st.strength_interval.upper,
            e.strength_inside ? "" : " (target outside)", st.weibull_modulus,
            st.modulus_interval.lower, st.modulus_interval.upper,
            e.modulus_inside ? "" : " (target outside)", st.mle_weibull_modulus, st.seconds,
            st.extended_from > 0
                ? fmt::format(" (the first {} realizations from the previous stage)",
                              st.extended_from)
                : "",
            e.met ? ": targets met" : "");
    }

    uq::Console* console() const { return console_; }

  private:
    const uq::Study& study_;
    const Simulator& simulate_;
    uq::Console* console_;
};

}  // namespace

Evaluation rescaled(const Evaluation& e, const CalibrationSection& c, int index) {
    Evaluation out = e;
    const double sc = e.statistics.characteristic_strength_mpa;
    if (!(std::isfinite(sc) && sc > 0)) return out;
    // Every force, hence every strength of every realization, is proportional to s with the
    // motion unchanged: sigma_c, its interval and the ML sigma_c scale by f, m and its
    // interval do not move.
    const double f = c.target_strength_mpa / sc;
    out.scale = e.scale * f;
    auto& st = out.statistics;
    st.characteristic_strength_mpa *= f;
    st.strength_interval.lower *= f;
    st.strength_interval.upper *= f;
    st.mle_characteristic_strength_mpa *= f;
    out.rescaled_from = index;
    out.objective = objective(c, st);
    judge(out, c);
    return out;
}

const std::vector<std::string>& similarity_keys() {
    static const std::vector<std::string> keys{"contact.modulus_pa", "bond.modulus_pa",
                                               "bond.tensile_strength_pa", "bond.cohesion_pa"};
    return keys;
}

uq::Study apply_variables(const uq::Study& base, const std::vector<double>& variables,
                          double scale) {
    uq::Study s = base;
    const auto& c = section(base);
    for (std::size_t i = 0; i < variables.size() && i < c.parameters.size(); ++i) {
        const auto keys = uq::split_tied_keys(c.parameters[i]);
        const double first = uq::get_numeric(base, keys.front());
        uq::set_numeric(s, keys.front(), variables[i]);
        for (std::size_t k = 1; k < keys.size(); ++k)
            uq::set_numeric(s, keys[k], uq::get_numeric(base, keys[k]) * (variables[i] / first));
    }
    if (scale != 1) {
        for (const auto& key : similarity_keys())
            uq::set_numeric(s, key, uq::get_numeric(s, key) * scale);
        s.loading.plate_velocity_m_per_s *= std::sqrt(scale);
    }
    return s;
}

double to_parameter(double u, double lower, double upper) {
    u = std::clamp(u, 0.0, 1.0);
    if (lower > 0 && upper > 0) return lower * std::pow(upper / lower, u);
    return lower + (upper - lower) * u;
}

double to_unit(double value, double lower, double upper) {
    if (lower > 0 && upper > 0 && value > 0)
        return std::log(value / lower) / std::log(upper / lower);
    return (value - lower) / (upper - lower);
}

double objective(const CalibrationSection& target, const Statistics& s) {
    if (!std::isfinite(s.characteristic_strength_mpa) || s.characteristic_strength_mpa <= 0)
        return 1e6;  // a failed or meaningless simulation: far from any target
    const double es = s.characteristic_strength_mpa / target.target_strength_mpa - 1;
    const double em = std::isfinite(s.weibull_modulus)
                          ? s.weibull_modulus / target.target_weibull_modulus - 1
                          : 1e3;
    return es * es + em * em;
}

void validate_calibration_study(const uq::Study& study) {
    const std::string file = file_of(study);
    if (!study.sweeps.empty())
        throw uq::StudyError(
            fmt::format("{}: key 'sweep': a calibration study takes no [[sweep]] (it varies "
                        "calibration.parameters itself)",
                        file));
    if (study.specimen.diameters_mm.size() != 1)
        throw uq::StudyError(
            fmt::format("{}: key 'specimen.diameters_mm': a calibration study needs exactly one "
                        "particle size (docs/model.md 7.1: 1.18 mm)",
                        file));
    const auto& c = section(study);
    bool varies_field = false;
    for (const auto& p : c.parameters)
        for (const auto& key : uq::split_tied_keys(p))
            if (key == "field.cov") varies_field = true;
    if (study.field.cov <= 0 && !varies_field)
        throw uq::StudyError(
            fmt::format("{}: key 'field.cov' = 0: a homogeneous particle has no Weibull "
                        "modulus to calibrate; give a COV > 0",
                        file));
}

namespace {

// Route "similarity": a safeguarded secant on ln m against ln x (x the scatter variable),
// and the scale set after every evaluation so that sigma_c meets its target.
void similarity_search(const uq::Study& study, Search& search, CalibrationOutcome& out) {
    const auto& c = section(study);
    const double lo = c.lower.front(), hi = c.upper.front();
    const auto key = uq::split_tied_keys(c.parameters.front()).front();
    double x = std::clamp(uq::get_numeric(study, key), lo, hi);
    double scale = 1;
    // d ln m / d ln x: m falls about as 1/COV for a lognormal strength field (a first guess,
    // replaced by the secant as soon as two points exist); d ln sigma_c / d ln x starts at 0.
    double slope_m = -1.0, slope_s = 0.0;
    const double ls_t = std::log(c.target_strength_mpa);
    const int stages = static_cast<int>(c.stage_realizations.size());
    const int n_last = static_cast<int>(c.stage_realizations.back());
    for (int stage = 0; stage < stages; ++stage) {
        const bool last = stage + 1 == stages;
        // The least-squares m of N strengths grows with N (uq::lsq_modulus_bias): an
        // intermediate stage aims at the m its N would show where the last stage's N shows the
        // target, so that the last stage starts at the root instead of a few per cent short.
        const int n_stage = static_cast<int>(c.stage_realizations[static_cast<std::size_t>(stage)]);
        const double lm_t =
            std::log(c.target_weibull_modulus) +
            (last || n_stage < 3 || n_last < 3
                 ? 0.0
                 : std::log(uq::lsq_modulus_bias(n_stage) / uq::lsq_modulus_bias(n_last)));
        if (search.console() && !last)
            search.console()->info(fmt::format(
                "stage {} (N = {}) aims at m = {:.3f}: the least-squares m of {} "
                "strengths where {} give the target {}",
                stage, n_stage, std::exp(lm_t), n_stage, n_last, c.target_weibull_modulus));
        // This stage's evaluations (common random numbers), as indices: the history grows
        // and moves its elements.
        std::vector<std::size_t> points;
        double below = lo, above = hi;  // bracket of the root in x, from this stage
        bool stage_done = false;
        while (!stage_done) {
            if (!search.budget_left()) {
                out.stop_reason = "calibration.max_evaluations reached";
                return;
            }
            const Evaluation& e = search.evaluate({x}, scale, stage);
            const auto& st = e.statistics;
            if (!std::isfinite(st.weibull_modulus) ||
                !std::isfinite(st.characteristic_strength_mpa) ||
                st.characteristic_strength_mpa <= 0)
                throw std::runtime_error(fmt::format(
                    "evaluation {} gave no Weibull fit (sigma_c = {}, m = {}): check the study's "
                    "failures",
                    search.history.size() - 1, st.characteristic_strength_mpa, st.weibull_modulus));
            points.push_back(search.history.size() - 1);
            const double lm = std::log(st.weibull_modulus);
            const double ls = std::log(st.characteristic_strength_mpa / e.scale);  // at scale 1
            if (points.size() >= 2) {
                const Evaluation& p = search.history[points[points.size() - 2]];
                const double dx = std::log(x) - std::log(p.variables.front());
                if (std::fabs(dx) > 1e-9) {
                    const double sm = (lm - std::log(p.statistics.weibull_modulus)) / dx;
                    // Only a falling m is physical here; a secant that says otherwise is noise.
                    if (sm < -0.05) slope_m = sm;
                    slope_s =
                        (ls - std::log(p.statistics.characteristic_strength_mpa / p.scale)) / dx;
                }
            }
            (lm > lm_t ? below : above) = x;  // m above target: the root has a larger x
            // An intermediate stage ends when the estimate of m is within one standard error of
            // the stage's aim (from the width of its 95 % interval), not merely when the target is
            // somewhere inside the interval: the next stage then starts close to the root. The
            // last stage ends when the target m is inside its interval (and within the
            // tolerance): sigma_c is then put on its target by the similarity itself, exactly
            // (see rescaled()), so the match of docs/model.md 7.1 needs no further evaluation.
            const double se =
                std::log(st.modulus_interval.upper / st.modulus_interval.lower) / (2 * 1.96);
            const bool close = std::isfinite(se) ? std::fabs(lm - lm_t) <= se : e.modulus_inside;
            const bool m_met =
                e.modulus_inside &&
                std::fabs(st.weibull_modulus / c.target_weibull_modulus - 1) <= c.tolerance;
            stage_done = last ? m_met : close;
            // Next point: the root of the local model, kept inside the bracket.
            double next = std::exp(std::log(x) + (lm_t - lm) / slope_m);
            if (next <= below || next >= above) next = std::sqrt(below * above);
            next = std::clamp(next, lo, hi);
            const double next_scale =
                std::exp(ls_t - (ls + slope_s * (std::log(next) - std::log(x))));
            const bool pinned = (x == lo && next == lo) || (x == hi && next == hi);
            // At a bound with the target still inside the interval, the bound is as close as the
            // search may go: the stage ends there.
            if (!stage_done && pinned && e.modulus_inside) stage_done = last ? m_met : true;
            if (!stage_done && pinned) {
                out.stop_reason = fmt::format(
                    "target m = {} unreachable within [{}, {}] of {}: m = {:.3g} [{:.3g}, {:.3g}] "
                    "at the "
                    "bound",
                    c.target_weibull_modulus, lo, hi, c.parameters.front(), st.weibull_modulus,
                    st.modulus_interval.lower, st.modulus_interval.upper);
                return;
            }
            if (stage_done && last) break;
            // A stage that ended here starts the next one at the same point: its realizations
            // are the first of the next stage's (common random numbers), which then only adds
            // the new ones (see monte_carlo_simulator). The next stage's aim is the target seen
            // by its larger N, so the point is as close to it as it was to this stage's aim.
            if (stage_done) continue;
            x = next;
            scale = next_scale;
        }
    }
    out.stop_reason = "both targets inside the final stage's intervals";
}

struct NloptContext {
    const uq::Study* study;
    Search* search;
    int stage;
    std::exception_ptr error;
};

double nlopt_objective(const std::vector<double>& u, std::vector<double>& grad, void* data) {
    auto& ctx = *static_cast<NloptContext*>(data);
    if (!grad.empty()) throw std::logic_error("calibration uses derivative-free algorithms only");
    const auto& c = section(*ctx.study);
    try {
        if (!ctx.search->budget_left()) throw nlopt::forced_stop();
        std::vector<double> v;
        for (std::size_t i = 0; i < u.size(); ++i)
            v.push_back(to_parameter(u[i], c.lower[i], c.upper[i]));
        const Evaluation& e = ctx.search->evaluate(v, 1, ctx.stage);
        const bool last = ctx.stage + 1 == static_cast<int>(c.stage_realizations.size());
        if (last ? e.met : (e.strength_inside && e.modulus_inside)) throw nlopt::forced_stop();
        return e.objective;
    } catch (const nlopt::forced_stop&) {
        throw;
    } catch (...) {
        // NLopt would swallow the message; keep it and stop.
        ctx.error = std::current_exception();
        throw nlopt::forced_stop();
    }
}

// Route "strengths": NLopt stage by stage, each stage starting from the previous one's last point.
void optimizer_search(const uq::Study& study, Search& search, CalibrationOutcome& out) {
    const auto& c = section(study);
    const std::size_t n = c.parameters.size();
    std::vector<double> u(n);
    for (std::size_t i = 0; i < n; ++i)
        u[i] =
            std::clamp(to_unit(uq::get_numeric(study, uq::split_tied_keys(c.parameters[i]).front()),
                               c.lower[i], c.upper[i]),
                       0.0, 1.0);
    const int stages = static_cast<int>(c.stage_realizations.size());
    for (int stage = 0; stage < stages; ++stage) {
        NloptContext ctx{&study, &search, stage, nullptr};
        nlopt::opt opt(c.algorithm.c_str(), static_cast<unsigned>(n));
        opt.set_lower_bounds(std::vector<double>(n, 0.0));
        opt.set_upper_bounds(std::vector<double>(n, 1.0));
        opt.set_min_objective(nlopt_objective, &ctx);
        opt.set_xtol_abs(1e-3);
        // A first step of a quarter of the range: wide enough to see the trend through the
        // Monte Carlo noise of a finite sample.
        opt.set_initial_step(std::vector<double>(n, 0.25));
        double best = 0;
        nlopt::result result = nlopt::FAILURE;
        try {
            result = opt.optimize(u, best);
        } catch (const nlopt::roundoff_limited&) {
            result = nlopt::ROUNDOFF_LIMITED;
        } catch (const nlopt::forced_stop&) {
            result = nlopt::FORCED_STOP;
        } catch (const std::invalid_argument& e) {
            throw std::runtime_error(std::string("NLopt refused the problem: ") + e.what());
        }
        if (ctx.error) std::rethrow_exception(ctx.error);
        // Continue from the best point of this stage.
        const Evaluation* best_e = nullptr;
        for (const auto& e : search.history)
            if (e.stage == stage && (!best_e || e.objective < best_e->objective)) best_e = &e;
        if (best_e)
            for (std::size_t i = 0; i < n; ++i)
                u[i] = to_unit(best_e->variables[i], c.lower[i], c.upper[i]);
        if (!search.budget_left()) {
            out.stop_reason = "calibration.max_evaluations reached";
            return;
        }
        if (result != nlopt::FORCED_STOP && stage + 1 == stages) {
            out.stop_reason = fmt::format("NLopt stopped (result {}) before the targets were met",
                                          static_cast<int>(result));
            return;
        }
    }
    out.stop_reason = "both targets inside the final stage's intervals";
}

}  // namespace

CalibrationOutcome calibrate(const uq::Study& study, const Simulator& simulate,
                             uq::Console* console) {
    validate_calibration_study(study);
    const auto& c = section(study);
    CalibrationOutcome out;
    Search search(study, simulate, console);
    if (c.route == "similarity")
        similarity_search(study, search, out);
    else
        optimizer_search(study, search, out);
    out.history = search.history;
    if (out.history.empty()) throw std::runtime_error("calibration made no evaluation");
    // The result is the last evaluation of the furthest stage reached: the most realizations,
    // and the search's latest answer (earlier stages only steered it).
    const int reached = out.history.back().stage;
    const Evaluation* pick = nullptr;
    for (const auto& e : out.history)
        if (e.stage == reached && (!pick || (e.met && !pick->met) ||
                                   (e.met == pick->met && e.objective < pick->objective)))
            pick = &e;
    out.best = *pick;
    // Route similarity: sigma_c is put on its target by one last rescaling of the chosen
    // evaluation (exact by the similarity); the search itself only had to match m.
    if (c.route == "similarity")
        out.best = rescaled(*pick, c, static_cast<int>(pick - out.history.data()));
    out.calibrated = apply_variables(study, out.best.variables, out.best.scale);
    out.converged = out.best.met && reached + 1 == static_cast<int>(c.stage_realizations.size());
    if (out.converged) out.stop_reason = "both targets inside the final stage's intervals";
    for (std::size_t i = 0; i < c.parameters.size(); ++i)
        for (const auto& key : uq::split_tied_keys(c.parameters[i]))
            out.changes +=
                fmt::format("{}{}: {:.6g} -> {:.6g}", out.changes.empty() ? "" : "; ", key,
                            uq::get_numeric(study, key), uq::get_numeric(out.calibrated, key));
    if (c.route == "similarity") {
        for (const auto& key : similarity_keys())
            out.changes += fmt::format("; {}: {:.6g} -> {:.6g}", key, uq::get_numeric(study, key),
                                       uq::get_numeric(out.calibrated, key));
        out.changes += fmt::format(
            "; loading.plate_velocity_m_per_s: {:.6g} -> {:.6g} (similarity scale s = {:.5g}, "
            "velocity x sqrt(s))",
            study.loading.plate_velocity_m_per_s, out.calibrated.loading.plate_velocity_m_per_s,
            out.best.scale);
    }
    return out;
}

std::string history_csv(const uq::Study& study, const std::vector<Evaluation>& history) {
    std::string out = "evaluation,stage,realizations";
    for (const auto& p : section(study).parameters) out += "," + p;
    out +=
        ",scale,sigma_c_mpa,sigma_c_lower,sigma_c_upper,m,m_lower,m_upper,m_ml,sigma_c_ml_mpa,"
        "objective,"
        "targets_met,rescaled_from,seconds\n";
    for (std::size_t k = 0; k < history.size(); ++k) {
        const auto& e = history[k];
        const auto& s = e.statistics;
        out += fmt::format("{},{},{}", k, e.stage, e.realizations);
        for (double v : e.variables) out += fmt::format(",{:.8g}", v);
        out += fmt::format(
            ",{:.8g},{:.6g},{:.6g},{:.6g},{:.6g},{:.6g},{:.6g},{:.6g},{:.6g},{:.6g},{},{},{:.1f}\n",
            e.scale, s.characteristic_strength_mpa, s.strength_interval.lower,
            s.strength_interval.upper, s.weibull_modulus, s.modulus_interval.lower,
            s.modulus_interval.upper, s.mle_weibull_modulus, s.mle_characteristic_strength_mpa,
            e.objective, e.met ? 1 : 0, e.rescaled_from, s.seconds);
    }
    return out;
}

}  // namespace rftdem::calibration

namespace rftdem::calibration {

uq::TableFile history_table(const uq::Study& study, const CalibrationOutcome& outcome) {
    const auto& c = section(study);
    uq::TableFile t;
    t.kind = "calibration";
    t.group = "history";
    t.study_text = uq::to_toml(study);
    auto rows = outcome.history;
    rows.push_back(outcome.best);  // the result, last: rescaled_from says whether it was run
    auto column = [&](std::string name, std::string unit, std::string description, auto get) {
        uq::TableColumn col{std::move(name), std::move(unit), std::move(description), {}};
        for (const auto& e : rows) col.values.push_back(get(e));
        t.columns.push_back(std::move(col));
    };
    column("stage", "1", "index into calibration.stage_realizations",
           [](const Evaluation& e) { return e.stage; });
    column("realizations", "1", "N, crushes of the evaluation",
           [](const Evaluation& e) { return e.realizations; });
    for (std::size_t i = 0; i < c.parameters.size(); ++i)
        column("variable_" + std::to_string(i), "as the study key",
               "calibration.parameters[" + std::to_string(i) + "] = " + c.parameters[i],
               [i](const Evaluation& e) { return e.variables.at(i); });
    column("scale", "1", "similarity factor on moduli and strengths (plate velocity x sqrt)",
           [](const Evaluation& e) { return e.scale; });
    using S = Statistics;
    auto stat = [&](const char* name, const char* unit, const char* description, double S::*m) {
        column(name, unit, description, [m](const Evaluation& e) { return e.statistics.*m; });
    };
    stat("sigma_c_mpa", "MPa", "characteristic strength, least squares",
         &S::characteristic_strength_mpa);
    column("sigma_c_lower_mpa", "MPa", "bootstrap interval of sigma_c, lower end",
           [](const Evaluation& e) { return e.statistics.strength_interval.lower; });
    column("sigma_c_upper_mpa", "MPa", "bootstrap interval of sigma_c, upper end",
           [](const Evaluation& e) { return e.statistics.strength_interval.upper; });
    stat("m", "1", "Weibull modulus, least squares", &S::weibull_modulus);
    column("m_lower", "1", "bootstrap interval of m, lower end",
           [](const Evaluation& e) { return e.statistics.modulus_interval.lower; });
    column("m_upper", "1", "bootstrap interval of m, upper end",
           [](const Evaluation& e) { return e.statistics.modulus_interval.upper; });
    stat("m_ml", "1", "Weibull modulus, maximum likelihood", &S::mle_weibull_modulus);
    stat("sigma_c_ml_mpa", "MPa", "characteristic strength, maximum likelihood",
         &S::mle_characteristic_strength_mpa);
    column("objective", "1", "(sigma_c/target - 1)^2 + (m/target - 1)^2",
           [](const Evaluation& e) { return e.objective; });
    column("targets_met", "1", "1 = both targets inside the intervals and within the tolerance",
           [](const Evaluation& e) { return e.met ? 1.0 : 0.0; });
    column("rescaled_from", "1",
           "-1 = run; k = evaluation k carried by the similarity to sigma_c on target",
           [](const Evaluation& e) { return e.rescaled_from; });
    stat("seconds", "s", "wall time of the evaluation's own crushes when they ran", &S::seconds);
    column("extended_from", "1", "realizations taken over from the same point's smaller evaluation",
           [](const Evaluation& e) { return e.statistics.extended_from; });
    t.attributes = {{"route", c.route},
                    {"stop_reason", outcome.stop_reason},
                    {"converged", outcome.converged ? "yes" : "no"},
                    {"changes", outcome.changes},
                    {"target_strength_mpa", fmt::format("{}", c.target_strength_mpa)},
                    {"target_weibull_modulus", fmt::format("{}", c.target_weibull_modulus)}};
    return t;
}

}  // namespace rftdem::calibration
