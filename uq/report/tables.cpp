#include "uq/report/tables.hpp"
#include "uq/store/metrics.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>

#include "uq/stats/control_variate.hpp"
#include "uq/stats/size_effect.hpp"
#include "uq/report/summary.hpp"
#include "uq/stats/weibull.hpp"

namespace rftdem::uq {
namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
}  // namespace

std::string summary_table(const std::vector<SweepPointSummary>& summaries) {
    auto num = [](double v, const char* f = "{:.2f}") {
        return std::isfinite(v) ? fmt::format(fmt::runtime(f), v) : std::string("-");
    };
    auto ci = [&](const ConfidenceInterval& c) {
        return std::isfinite(c.lower) ? fmt::format("[{:.2f}, {:.2f}]", c.lower, c.upper)
                                      : std::string("");
    };
    std::size_t w = 10;
    for (const auto& s : summaries) w = std::max(w, s.label.size());
    std::string out =
        fmt::format("{:<{}}  {:>4}  {:>14}  {:>24}  {:>20}  {:>6}  {:>9}  {:>6}  {:>36}\n",
                    "sweep point", w, "N", "sigma mean(sd)", "sigma_c LSQ [CI] MPa", "m LSQ [CI]",
                    "R2", "sigma_c ML", "m ML", "size slope b");
    bool paired = false, paired_cv = false;
    for (const auto& s : summaries) {
        std::string b = "-";
        if (s.size_effect) {
            b = fmt::format("{:.3f}", s.size_effect->slope);
            if (std::isfinite(s.size_effect->slope_interval.lower))
                b += fmt::format(" +-{:.3f}", 0.5 * s.size_effect->slope_interval.width());
        }
        const auto& mv = s.metrics;
        const double pb = value_of(mv, metric::paired_slope),
                     lo = value_of(mv, metric::paired_slope_lower),
                     hi = value_of(mv, metric::paired_slope_upper),
                     cb = value_of(mv, metric::paired_slope_cv),
                     clo = value_of(mv, metric::paired_slope_cv_lower),
                     chi = value_of(mv, metric::paired_slope_cv_upper),
                     used = value_of(mv, metric::paired_slope_cv_used);
        if (std::isfinite(pb)) {
            b += fmt::format(", paired {:.3f} +-{:.3f}", pb, 0.5 * (hi - lo));
            paired = true;
        }
        if (used == 1) {
            b += fmt::format(", cv {:.3f} +-{:.3f}", cb, 0.5 * (chi - clo));
            paired_cv = true;
        } else if (used == 0) {
            b += ", cv: plain";
            paired_cv = true;
        }
        out += fmt::format(
            "{:<{}}  {:>4}  {:>14}  {:>24}  {:>20}  {:>6}  {:>9}  {:>6}  {:>36}\n", s.label, w,
            s.realizations,
            fmt::format("{:.2f}({:.2f})", s.mean_crushing_strength_mpa, s.sd_crushing_strength_mpa),
            num(s.lsq.characteristic_strength) + " " + ci(s.intervals.lsq_characteristic_strength),
            num(s.lsq.weibull_modulus) + " " + ci(s.intervals.lsq_weibull_modulus),
            num(s.lsq.r_squared, "{:.3f}"), num(s.mle.characteristic_strength),
            num(s.mle.weibull_modulus), b);
    }
    if (paired)
        out +=
            "(size slope b: over the sizes' sigma_c, t interval; paired: the mean of each "
            "realization's own slope "
            "across the sizes, t interval over the realizations)\n";
    if (paired_cv)
        out +=
            "(cv: the paired slope corrected by the control variate, each realization's slope "
            "regressed on the slopes of its field statistics across the sizes; 'plain' where "
            "they explain too little)\n";
    const auto notes = summary_notes(summaries);
    if (!notes.empty()) out += "\n";
    for (const auto& n : notes) out += "note: " + n + "\n";
    return out;
}

std::vector<std::string> summary_notes(const std::vector<SweepPointSummary>& summaries) {
    std::vector<std::string> notes;
    for (const auto& s : summaries) {
        const double unfailed = value_of(s.metrics, metric::dem_unfailed_crushes, 0);
        if (unfailed > 0)
            notes.push_back(fmt::format(
                "{}: {:.0f} crush(es) ended without failure (displacement or step limit) "
                "and have no strength; the statistics use the {} that failed",
                s.label, unfailed, s.realizations));
        if (const double bounded = value_of(s.metrics, metric::field_bounded_friction_bonds, 0);
            bounded > 0)
            notes.push_back(fmt::format(
                "{}: the friction angle of {:.0f} bond(s) (all realizations together) was "
                "capped at field.friction_angle_max_deg",
                s.label, bounded));
        if (value_of(s.metrics, metric::field_statistics_of_modulus_field, 0) == 1)
            notes.push_back(fmt::format(
                "{}: the field statistics (the mean and minimum ball coefficient, the "
                "control variate's controls, the luck of the draw) describe the modulus "
                "field: with field.independent the strengths have fields of their own, "
                "which these do not describe",
                s.label));
        const double z = value_of(s.metrics, metric::field_crushed_mean_z);
        const auto cv = control_variate_from_metrics(s.metrics);
        const bool cv_used = cv && cv->used;
        // Two standard errors: a cell in twenty shows this by chance, and then its plain
        // estimates are off by about that much of their own scatter.
        if (std::abs(z) >= 2)
            notes.push_back(fmt::format(
                "{}: the crushed fields are a {} draw: their mean ball coefficient lies {:.1f} "
                "standard errors {} its mean over the field draws; {}",
                s.label, z > 0 ? "strong" : "weak", std::abs(z), z > 0 ? "above" : "below",
                cv_used
                    ? "the plain estimates (LSQ, ML, moments) carry that luck as far as the field "
                      "sets the strengths, and the control variate corrects it"
                    : "the field statistics explain too little of the strengths here for the "
                      "control variate to correct it, so the plain estimates stand with their "
                      "intervals"));
        const bool weibull = std::isfinite(s.lsq.weibull_modulus);
        if (weibull && static_cast<std::size_t>(s.realizations) < kMinForIntervals)
            notes.push_back(fmt::format(
                "{}: {} failures are too few for intervals; the fit is shown without them", s.label,
                s.realizations));
        else if (weibull && s.realizations < kFewRealizations)
            notes.push_back(fmt::format(
                "{}: only {} failures: the bootstrap intervals are approximate and tend to be "
                "too narrow",
                s.label, s.realizations));
    }
    return notes;
}

std::vector<std::string> cells_without_fit(const Study& study,
                                           const std::vector<SweepPointSummary>& summaries) {
    std::vector<std::string> out;
    const auto points = sweep_points(study);
    const std::size_t sizes = study.specimen.diameters_mm.size();
    for (const auto& s : summaries) {
        const auto& point = points[static_cast<std::size_t>(s.sweep_point) / sizes].study;
        const bool wanted = is_random(point) && point.monte_carlo.realizations >= 2;
        if ((wanted && !std::isfinite(s.lsq.weibull_modulus)) ||
            !std::isfinite(s.lsq.characteristic_strength))
            out.push_back(fmt::format("{}: {} real failure(s), not enough for {}", s.label,
                                      s.realizations, wanted ? "a Weibull fit" : "a strength"));
    }
    return out;
}

std::string control_variate_table(const std::vector<SweepPointSummary>& summaries) {
    auto num = [](double v, const char* f = "{:.2f}") {
        return std::isfinite(v) ? fmt::format(fmt::runtime(f), v) : std::string("-");
    };
    auto with_ci = [&](double v, const ConfidenceInterval& iv) {
        return fmt::format("{} [{}, {}]", num(v), num(iv.lower), num(iv.upper));
    };
    std::size_t w = 10;
    bool any = false;
    for (const auto& s : summaries) {
        w = std::max(w, s.label.size());
        any = any || control_variate_from_metrics(s.metrics).has_value();
    }
    if (!any) return "";
    std::string out = fmt::format(
        "{:<{}}  {:>22}  {:>4}  {:>6}  {:>6}  {:>22}  {:>18}  {:>22}  {:>18}  {:>12}\n",
        "control variate", w, "estimator", "N", "draws", "adj R2", "sigma_c cv [CI] MPa",
        "m cv [CI]", "sigma_c moments [CI]", "m moments [CI]", "worth s / m");
    for (const auto& s : summaries) {
        const auto cv = control_variate_from_metrics(s.metrics);
        if (!cv) continue;
        const std::string estimator = cv->used ? "control variate" : "plain (" + cv->reason + ")";
        out += fmt::format(
            "{:<{}}  {:>22}  {:>4}  {:>6}  {:>6}  {:>22}  {:>18}  {:>22}  {:>18}  {:>12}\n",
            s.label, w, estimator, cv->crushes, cv->draws, num(cv->adjusted_r_squared),
            with_ci(cv->controlled.characteristic_strength,
                    cv->controlled.characteristic_strength_interval),
            with_ci(cv->controlled.weibull_modulus, cv->controlled.weibull_modulus_interval),
            with_ci(cv->plain.characteristic_strength, cv->plain.characteristic_strength_interval),
            with_ci(cv->plain.weibull_modulus, cv->plain.weibull_modulus_interval),
            num(cv->strength_equivalent_crushes, "{:.1f}") + " / " +
                num(cv->modulus_equivalent_crushes, "{:.1f}"));
    }
    return out +
           "(moments: sigma_c and m from the mean and sd of ln(sigma); worth: plain crushes one "
           "controlled crush "
           "is worth, (plain width / cv width)^2)\n";
}

std::string cost_table(const Study& study, const std::vector<RealizationRecord>& records,
                       int reference) {
    const auto cells = study_cells(study);
    const auto points = sweep_points(study);
    const std::size_t n_sizes = study.specimen.diameters_mm.size();
    if (reference < 0 || static_cast<std::size_t>(reference) >= points.size())
        throw std::invalid_argument(fmt::format(
            "--reference {}: the study has sweep points 0 to {}", reference, points.size() - 1));
    std::map<std::pair<int, int>, const RealizationRecord*> by;
    for (const auto& r : records) by[{r.sweep_point, r.realization}] = &r;
    auto num = [](double v, const char* f = "{:.3f}") {
        return std::isfinite(v) ? fmt::format(fmt::runtime(f), v) : std::string("-");
    };
    std::size_t w = 10;
    for (const auto& c : cells) w = std::max(w, c.label.size());
    std::string out = fmt::format(
        "paired against sweep point {} ({}): the same realizations (fields) at each point\n"
        "{:<{}}  {:>5}  {:>22}  {:>10}  {:>10}  {:>12}  {:>10}\n",
        reference, points[static_cast<std::size_t>(reference)].label(), "sweep point", w, "pairs",
        "sigma ratio [95 % CI]", "max |dev|", "s/crush", "time ratio", "steps");
    for (const auto& c : cells) {
        const Cell& ref = cells[static_cast<std::size_t>(reference) * n_sizes +
                                static_cast<std::size_t>(c.size_index)];
        std::vector<double> logs;
        double wall = 0, ref_wall = 0, steps = 0, worst = 0;
        int timed = 0;
        for (const auto& [key, r] : by) {
            if (key.first != c.index) continue;
            wall += r->wall_seconds;
            steps += static_cast<double>(r->steps);
            ++timed;
            const auto it = by.find({ref.index, key.second});
            if (it == by.end()) continue;
            ref_wall += it->second->wall_seconds;
            if (!r->failed_by_drop || !it->second->failed_by_drop) continue;
            const double l = std::log(r->crushing_strength_mpa / it->second->crushing_strength_mpa);
            logs.push_back(l);
            worst = std::max(worst, std::abs(std::expm1(l)));
        }
        std::string ratio = logs.size() == 1 ? num(std::exp(logs[0])) : "-";
        if (logs.size() >= 2) {
            const auto [mean, half] = mean_with_t_half_width(logs, 0.95);
            ratio = fmt::format("{} [{}, {}]", num(std::exp(mean)), num(std::exp(mean - half)),
                                num(std::exp(mean + half)));
        }
        out += fmt::format("{:<{}}  {:>5}  {:>22}  {:>10}  {:>10}  {:>12}  {:>10}\n", c.label, w,
                           logs.size(), ratio, logs.empty() ? "-" : num(100 * worst, "{:.1f} %"),
                           timed ? num(wall / timed, "{:.1f}") : "-",
                           ref_wall > 0 ? num(wall / ref_wall, "{:.2f}") : "-",
                           timed ? num(steps / timed, "{:.0f}") : "-");
    }
    return out +
           "(sigma ratio: geometric mean of sigma / sigma at the reference over the pairs, t "
           "interval; max |dev|: "
           "the largest single-pair deviation; time ratio: total crush seconds over the "
           "reference's on the same "
           "realizations)\n";
}

std::string error_table(const std::vector<SweepPointSummary>& summaries) {
    auto num = [](double v, const char* f) {
        return std::isfinite(v) ? fmt::format(fmt::runtime(f), v) : std::string("-");
    };
    std::size_t w = 10;
    for (const auto& s : summaries) w = std::max(w, s.label.size());
    std::string out =
        fmt::format("{:<{}}  {:>10}  {:>10}  {:>6}  {:>9}  {:>12}  {:>12}  {:>10}  {:>9}\n",
                    "sweep point", w, "field var", "worst pt", "modes", "jitter", "sigma_c CI %",
                    "m CI width", "steps", "s/real");
    for (const auto& s : summaries) {
        const auto& iv = s.intervals;
        const double sc_rel =
            std::isfinite(iv.lsq_characteristic_strength.lower)
                ? 100.0 * iv.lsq_characteristic_strength.width() / s.lsq.characteristic_strength
                : kNaN;
        out += fmt::format(
            "{:<{}}  {:>10}  {:>10}  {:>6}  {:>9}  {:>12}  {:>12}  {:>10}  {:>9}\n", s.label, w,
            num(value_of(s.metrics, metric::field_mean_variance_error), "{:.2e}"),
            num(value_of(s.metrics, metric::field_max_pointwise_variance_error), "{:.2e}"),
            num(value_of(s.metrics, metric::field_modes), "{:.0f}"),
            num(value_of(s.metrics, metric::field_jitter), "{:.0e}"), num(sc_rel, "{:.1f}"),
            num(iv.lsq_weibull_modulus.width(), "{:.2f}"),
            num(value_of(s.metrics, metric::dem_mean_steps), "{:.0f}"),
            num(value_of(s.metrics, metric::dem_mean_wall_seconds), "{:.1f}"));
    }
    return out;
}

}  // namespace rftdem::uq
