#include "calibration/calibrate.hpp"

#include <fmt/format.h>
#include <nlopt.hpp>

#include <cmath>
#include <limits>
#include <stdexcept>

namespace rftdem::calibration {
namespace {

struct Context {
    const uq::Study* study;
    const Simulator* simulate;
    uq::Console* console;
    std::vector<Evaluation>* history;
};

std::string format_parameters(const uq::Study& s, const std::vector<double>& p) {
    std::string out;
    for (std::size_t i = 0; i < p.size(); ++i)
        out += fmt::format("{}{} = {:.5g}", i ? ", " : "", s.calibration.parameters[i], p[i]);
    return out;
}

uq::Study with_parameters(const uq::Study& base, const std::vector<double>& p) {
    uq::Study s = base;
    for (std::size_t i = 0; i < p.size(); ++i) uq::set_numeric(s, base.calibration.parameters[i], p[i]);
    return s;
}

double nlopt_objective(const std::vector<double>& u, std::vector<double>& grad, void* data) {
    auto& ctx = *static_cast<Context*>(data);
    if (!grad.empty()) throw std::logic_error("calibration uses derivative-free algorithms only");
    const auto& c = ctx.study->calibration;
    Evaluation e;
    for (std::size_t i = 0; i < u.size(); ++i) e.parameters.push_back(to_parameter(u[i], c.lower[i], c.upper[i]));
    const int k = static_cast<int>(ctx.history->size());
    e.statistics = (*ctx.simulate)(with_parameters(*ctx.study, e.parameters), k);
    e.objective = objective(c, e.statistics);
    if (ctx.console)
        ctx.console->info(fmt::format("evaluation {}: {} -> sigma_c = {:.2f} MPa, m = {:.2f}, objective {:.3e}", k,
                                      format_parameters(*ctx.study, e.parameters),
                                      e.statistics.characteristic_strength_mpa, e.statistics.weibull_modulus,
                                      e.objective));
    ctx.history->push_back(e);
    return e.objective;
}

}  // namespace

double to_parameter(double u, double lower, double upper) {
    u = std::clamp(u, 0.0, 1.0);
    if (lower > 0 && upper > 0) return lower * std::pow(upper / lower, u);
    return lower + (upper - lower) * u;
}

double to_unit(double value, double lower, double upper) {
    if (lower > 0 && upper > 0 && value > 0) return std::log(value / lower) / std::log(upper / lower);
    return (value - lower) / (upper - lower);
}

double objective(const uq::CalibrationSection& target, const Statistics& s) {
    if (!std::isfinite(s.characteristic_strength_mpa) || s.characteristic_strength_mpa <= 0)
        return 1e6;  // a failed or meaningless simulation: far from any target
    const double es = s.characteristic_strength_mpa / target.target_strength_mpa - 1;
    // A homogeneous study has no Weibull modulus; only sigma_c can then be matched.
    const double em = std::isfinite(s.weibull_modulus) ? s.weibull_modulus / target.target_weibull_modulus - 1 : 0;
    return es * es + em * em;
}

void validate_calibration_study(const uq::Study& study) {
    const std::string file = study.source.empty() ? "study" : study.source.string();
    if (!study.sweeps.empty())
        throw uq::StudyError(fmt::format("{}: key 'sweep': a calibration study takes no [[sweep]] (it varies "
                                         "calibration.parameters itself)", file));
    if (study.specimen.diameters_mm.size() != 1)
        throw uq::StudyError(fmt::format("{}: key 'specimen.diameters_mm': a calibration study needs exactly one "
                                         "particle size (MODEL.md 7.1: 1.18 mm)", file));
    if (study.field.cov <= 0 && study.monte_carlo.realizations > 1)
        throw uq::StudyError(fmt::format("{}: key 'field.cov' = 0: a homogeneous particle has no Weibull "
                                         "modulus to calibrate; give a COV > 0", file));
    if (study.monte_carlo.realizations < 3)
        throw uq::StudyError(fmt::format("{}: key 'monte_carlo.realizations' = {}: a Weibull fit needs at least 3",
                                         file, study.monte_carlo.realizations));
}

CalibrationOutcome calibrate(const uq::Study& study, const Simulator& simulate, uq::Console* console) {
    validate_calibration_study(study);
    const auto& c = study.calibration;
    const std::size_t n = c.parameters.size();
    CalibrationOutcome out;
    Context ctx{&study, &simulate, console, &out.history};

    nlopt::opt opt(c.algorithm.c_str(), static_cast<unsigned>(n));
    opt.set_lower_bounds(std::vector<double>(n, 0.0));
    opt.set_upper_bounds(std::vector<double>(n, 1.0));
    opt.set_min_objective(nlopt_objective, &ctx);
    opt.set_maxeval(static_cast<int>(c.max_evaluations));
    // objective <= tol^2 implies both relative misfits are within tol.
    opt.set_stopval(c.tolerance * c.tolerance);
    opt.set_xtol_abs(1e-3);
    // A first step of a quarter of the range: wide enough to see the trend through the
    // Monte Carlo noise of a finite sample.
    opt.set_initial_step(std::vector<double>(n, 0.25));

    // Start from the study's own values (clamped into the bounds).
    std::vector<double> u(n);
    for (std::size_t i = 0; i < n; ++i)
        u[i] = std::clamp(to_unit(uq::get_numeric(study, c.parameters[i]), c.lower[i], c.upper[i]), 0.0, 1.0);
    double best = 0;
    nlopt::result result;
    try {
        result = opt.optimize(u, best);
    } catch (const nlopt::roundoff_limited&) {
        result = nlopt::ROUNDOFF_LIMITED;
    } catch (const nlopt::forced_stop&) {
        result = nlopt::FORCED_STOP;
    } catch (const std::invalid_argument& e) {
        throw std::runtime_error(std::string("NLopt refused the problem: ") + e.what());
    }
    switch (result) {
        case nlopt::STOPVAL_REACHED: out.stop_reason = "target reached within calibration.tolerance"; break;
        case nlopt::MAXEVAL_REACHED: out.stop_reason = "calibration.max_evaluations reached"; break;
        case nlopt::XTOL_REACHED: out.stop_reason = "parameters converged (step below 1e-3 of the range)"; break;
        case nlopt::FTOL_REACHED: out.stop_reason = "objective converged"; break;
        case nlopt::ROUNDOFF_LIMITED: out.stop_reason = "round-off limited (Monte Carlo noise dominates)"; break;
        default: out.stop_reason = fmt::format("NLopt result {}", static_cast<int>(result)); break;
    }
    if (out.history.empty()) throw std::runtime_error("calibration made no evaluation");
    out.best = out.history.front();
    for (const auto& e : out.history)
        if (e.objective < out.best.objective) out.best = e;
    out.calibrated = with_parameters(study, out.best.parameters);
    const double es = std::fabs(out.best.statistics.characteristic_strength_mpa / c.target_strength_mpa - 1);
    const double em = std::fabs(out.best.statistics.weibull_modulus / c.target_weibull_modulus - 1);
    out.converged = es <= c.tolerance && em <= c.tolerance;
    return out;
}

}  // namespace rftdem::calibration
