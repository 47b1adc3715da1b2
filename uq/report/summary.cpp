#include "uq/report/summary.hpp"
#include "uq/store/metrics.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <optional>
#include <set>

#include "uq/stats/control_variate.hpp"
#include "uq/stats/size_effect.hpp"
#include "uq/stats/weibull.hpp"

namespace rftdem::uq {
namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
}  // namespace

namespace {

// The study's control statistics as column indices into control_statistic_names() (the study
// validation has checked the names).
std::vector<int> control_columns(const Study& ps) {
    const auto& names = control_statistic_names();
    std::vector<int> cols;
    for (const auto& name : ps.monte_carlo.controls)
        cols.push_back(
            static_cast<int>(std::find(names.begin(), names.end(), name) - names.begin()));
    return cols;
}

// Slope of the least-squares line of y on x (NaN when the x are all equal).
double least_squares_slope(const std::vector<double>& x, const std::vector<double>& y) {
    const auto n = static_cast<double>(x.size());
    double mx = 0, my = 0;
    for (std::size_t k = 0; k < x.size(); ++k) {
        mx += x[k];
        my += y[k];
    }
    mx /= n;
    my /= n;
    double sxy = 0, sxx = 0;
    for (std::size_t k = 0; k < x.size(); ++k) {
        sxy += (x[k] - mx) * (y[k] - my);
        sxx += (x[k] - mx) * (x[k] - mx);
    }
    return sxy / sxx;
}

// The paired size-effect slope with the control variate (docs/model.md 5.3). A realization's
// slope b_i follows the slope, across the same sizes, of the logarithms of its own field
// statistics (a draw whose small particle sits on a strong patch has a steep b_i), and those
// cost a field draw: the cell's draws of realization r at every size are one field, so each
// draw gives the statistics' slopes too. The regression estimate of mean b corrects the crushed
// realizations' luck in their fields. The sizes' cells are first_cell, first_cell + 1, ...;
// nullopt when the draws do not cover every crushed realization at every size.
std::optional<MeanEstimate> paired_slope_control_variate(
    const Study& ps, const std::vector<double>& slopes, const std::vector<int>& realizations,
    const std::vector<double>& ln_d, const std::vector<FieldDrawRecord>& draws, int first_cell) {
    const std::size_t n_sizes = ln_d.size();
    const auto cols = control_columns(ps);
    // ln(statistic) per realization: [realization][control][size]
    std::map<int, std::vector<std::vector<double>>> logs;
    for (const auto& d : draws) {
        const int k = d.sweep_point - first_cell;
        if (k < 0 || k >= static_cast<int>(n_sizes) || d.realization >= ps.monte_carlo.field_draws)
            continue;
        auto& v = logs[d.realization];
        if (v.empty()) v.assign(cols.size(), std::vector<double>(n_sizes, kNaN));
        const auto st = d.statistics();
        for (std::size_t j = 0; j < cols.size(); ++j) {
            const double v_j = st[static_cast<std::size_t>(cols[j])];
            v[j][static_cast<std::size_t>(k)] = v_j > 0 ? std::log(v_j) : kNaN;
        }
    }
    auto row = [&](const std::vector<std::vector<double>>& v, std::vector<double>& out) {
        out.clear();
        for (const auto& ys : v) {
            for (double y : ys)
                if (!std::isfinite(y)) return false;
            out.push_back(least_squares_slope(ln_d, ys));
        }
        return true;
    };
    std::vector<std::vector<double>> x, all;
    std::vector<double> r;
    for (int i : realizations) {
        auto it = logs.find(i);
        if (it == logs.end() || !row(it->second, r)) return std::nullopt;
        x.push_back(r);
    }
    for (const auto& [i, v] : logs)
        if (row(v, r)) all.push_back(r);
    return control_variate_mean(slopes, x, all, ps.monte_carlo.confidence,
                                ps.monte_carlo.control_min_r2);
}

}  // namespace

std::vector<SweepPointSummary> summarize(const Study& study,
                                         const std::vector<RealizationRecord>& records,
                                         const std::vector<int>& caps,
                                         const std::vector<FieldDrawRecord>& draws) {
    const auto cells = study_cells(study);
    const auto points = sweep_points(study);
    std::vector<SweepPointSummary> out;
    std::map<int, std::vector<double>> strengths;
    std::map<int, std::vector<const RealizationRecord*>> by_cell;
    // docs/model.md 5: only a real failure has a crushing strength. A crush stopped by the
    // displacement or step limit is censored (its peak is a lower bound of a strength it never
    // reached); the fits leave it out and the summary counts it.
    for (const auto& r : records) {
        if (r.sweep_point >= 0 && static_cast<std::size_t>(r.sweep_point) < caps.size() &&
            r.realization >= caps[static_cast<std::size_t>(r.sweep_point)])
            continue;
        if (r.failed_by_drop) strengths[r.sweep_point].push_back(r.crushing_strength_mpa);
        by_cell[r.sweep_point].push_back(&r);
    }
    for (const auto& c : cells) {
        SweepPointSummary s;
        s.sweep_point = c.index;
        s.label = c.label;
        s.diameter_m = c.diameter_m;
        const auto& v = strengths[c.index];
        s.realizations = static_cast<int>(v.size());
        for (const auto& [k, val] : points[static_cast<std::size_t>(c.grid_point)].assignments)
            s.coordinates.push_back({k, val});
        s.coordinates.push_back({"diameter_mm", c.diameter_m * 1e3});
        s.lsq.characteristic_strength = kNaN;
        s.lsq.weibull_modulus = kNaN;
        s.mle = s.lsq;
        if (!v.empty()) {
            double mean = 0;
            for (double x : v) mean += x;
            mean /= static_cast<double>(v.size());
            double var = 0;
            for (double x : v) var += (x - mean) * (x - mean);
            s.mean_crushing_strength_mpa = mean;
            s.sd_crushing_strength_mpa =
                v.size() > 1 ? std::sqrt(var / static_cast<double>(v.size() - 1)) : 0;
            const bool spread =
                std::any_of(v.begin(), v.end(), [&](double x) { return x != v[0]; });
            if (v.size() >= 2 && spread) {
                s.lsq = fit_weibull_least_squares(v);
                s.mle = fit_weibull_maximum_likelihood(v);
                // A bootstrap of a handful of values resamples the same few numbers and
                // returns intervals narrower than the truth (two values give a zero-width
                // one): below kMinForIntervals there are no intervals, only the fit.
                if (v.size() >= kMinForIntervals)
                    s.intervals = bootstrap_weibull(
                        v, static_cast<int>(study.monte_carlo.bootstrap_resamples),
                        study.monte_carlo.confidence,
                        study.study.seed + static_cast<std::uint64_t>(c.index));
            } else if (v.size() == 1 || !spread) {
                // Deterministic (COV = 0) or one realization: sigma_c is the strength itself;
                // a Weibull modulus is undefined.
                s.lsq.characteristic_strength = mean;
                s.mle.characteristic_strength = mean;
            }
        }
        const Study& ps = points[static_cast<std::size_t>(c.grid_point)].study;
        if (ps.monte_carlo.estimator == "control_variate" && has_field(ps) && v.size() >= 3) {
            // docs/model.md 5.3: the crushed realizations' strengths against their field
            // statistics, and the cell's draws.
            std::map<int, std::vector<double>> stats_of;
            std::vector<std::vector<double>> all;
            for (const auto& d : draws) {
                if (d.sweep_point != c.index || d.realization >= ps.monte_carlo.field_draws)
                    continue;
                stats_of[d.realization] = d.statistics();
                all.push_back(d.statistics());
            }
            std::vector<double> y;
            std::vector<std::vector<double>> x;
            for (const auto* r : by_cell[c.index]) {
                auto it = stats_of.find(r->realization);
                if (!r->failed_by_drop || it == stats_of.end()) continue;
                y.push_back(r->crushing_strength_mpa);
                x.push_back(it->second);
            }
            if (y.size() >= 3 && all.size() > y.size()) {
                // How lucky the crushed fields are: their mean ln(mean coefficient) against the
                // draws', in standard errors of a mean of that many fields.
                double mc = 0, md = 0, vd = 0;
                for (const auto& row : x) mc += std::log(row[0]);
                mc /= static_cast<double>(x.size());
                for (const auto& row : all) md += std::log(row[0]);
                md /= static_cast<double>(all.size());
                for (const auto& row : all) vd += std::pow(std::log(row[0]) - md, 2);
                vd /= static_cast<double>(all.size() - 1);
                if (vd > 0)
                    s.metrics.push_back(
                        {metric::field_crushed_mean_z.name,
                         (mc - md) / std::sqrt(vd / static_cast<double>(x.size()))});
            }
            if (y.size() >= 3) {
                ControlVariateSettings cv;
                cv.controls = control_columns(ps);
                cv.min_r_squared = ps.monte_carlo.control_min_r2;
                cv.resamples = static_cast<int>(ps.monte_carlo.bootstrap_resamples);
                cv.confidence = ps.monte_carlo.confidence;
                cv.seed = study.study.seed + 7919 * static_cast<std::uint64_t>(c.index + 1);
                const auto fit = fit_control_variate(y, x, all, cv);
                for (auto& m : control_variate_metrics(fit)) s.metrics.push_back(std::move(m));
            }
        }
        if (!by_cell[c.index].empty()) {
            double wall = 0, steps = 0, dt = std::numeric_limits<double>::infinity();
            int limit_stops = 0;
            FieldSummary fs{};
            double weak = 0, fmin = std::numeric_limits<double>::infinity(), fmax = 0;
            for (const auto* r : by_cell[c.index]) {
                wall += r->wall_seconds;
                steps += static_cast<double>(r->steps);
                dt = std::min(dt, r->time_step_s);
                limit_stops += r->failed_by_drop ? 0 : 1;
                weak += r->field.weak_fraction;
                fmin = std::min(fmin, r->field.min);
                fmax = std::max(fmax, r->field.max);
                fs.bounded_friction_bonds += r->field.bounded_friction_bonds;
            }
            const double n = static_cast<double>(by_cell[c.index].size());
            s.metrics.push_back({metric::dem_mean_wall_seconds.name, wall / n});
            s.metrics.push_back({metric::dem_mean_steps.name, steps / n});
            s.metrics.push_back({metric::dem_min_time_step_s.name, dt});
            s.metrics.push_back(
                {metric::dem_unfailed_crushes.name, static_cast<double>(limit_stops)});
            s.metrics.push_back({metric::field_mean_weak_fraction.name, weak / n});
            s.metrics.push_back({metric::field_min_coefficient.name, fmin});
            s.metrics.push_back({metric::field_max_coefficient.name, fmax});
            s.metrics.push_back({metric::field_bounded_friction_bonds.name,
                                 static_cast<double>(fs.bounded_friction_bonds)});
            // The recorded field statistics follow summary_stream: with independent fields and
            // a random modulus that is the modulus field, which says nothing of the strengths'.
            const RandomProperties w = random_properties(ps);
            if (has_field(ps) && ps.field.independent && w.modulus &&
                (w.tensile_strength || w.cohesion || w.friction_angle))
                s.metrics.push_back({metric::field_statistics_of_modulus_field.name, 1});
        }
        out.push_back(std::move(s));
    }
    // Size effect per grid point (docs/model.md 5): ln sigma_c = a + b ln d over its sizes.
    const std::size_t n_sizes = study.specimen.diameters_mm.size();
    if (n_sizes >= 2) {
        for (std::size_t g = 0; g < points.size(); ++g) {
            std::vector<double> d, sc;
            for (std::size_t k = 0; k < n_sizes; ++k) {
                const auto& s = out[g * n_sizes + k];
                if (std::isfinite(s.lsq.characteristic_strength) &&
                    s.lsq.characteristic_strength > 0) {
                    d.push_back(s.diameter_m * 1e3);
                    sc.push_back(s.lsq.characteristic_strength);
                }
            }
            std::set<double> distinct(d.begin(), d.end());
            if (distinct.size() < 2) continue;
            const auto fit = fit_size_effect(d, sc, study.monte_carlo.confidence);
            for (std::size_t k = 0; k < n_sizes; ++k) out[g * n_sizes + k].size_effect = fit;
        }
        // The paired slope (docs/model.md 5): with paired streams every size of realization i
        // is carved from the same field, so each realization has its own slope b_i of ln sigma
        // on ln d; their mean, with a t interval over the realizations, resolves b far better
        // than the t interval over a handful of sizes.
        std::vector<double> ln_d(n_sizes);
        for (std::size_t k = 0; k < n_sizes; ++k) ln_d[k] = std::log(out[k].diameter_m * 1e3);
        for (std::size_t g = 0; g < points.size(); ++g) {
            std::map<int, std::vector<double>> ln_sigma;  // per realization, in size order
            for (std::size_t k = 0; k < n_sizes; ++k)
                for (const auto* r : by_cell[static_cast<int>(g * n_sizes + k)])
                    if (r->failed_by_drop && r->crushing_strength_mpa > 0) {
                        auto& v = ln_sigma[r->realization];
                        if (v.size() == k) v.push_back(std::log(r->crushing_strength_mpa));
                    }
            std::vector<double> slopes;
            std::vector<int> sloped;
            for (const auto& [i, ys] : ln_sigma)
                if (ys.size() == n_sizes) {  // every size, or the slopes are not comparable
                    const double b = least_squares_slope(ln_d, ys);
                    if (!std::isfinite(b)) continue;  // the sizes' diameters are all equal
                    slopes.push_back(b);
                    sloped.push_back(i);
                }
            if (slopes.size() < 3 || study.monte_carlo.independent_streams) continue;
            const auto [mean, half] = mean_with_t_half_width(slopes, study.monte_carlo.confidence);
            std::vector<NamedValue> pm{
                {metric::paired_slope.name, mean},
                {metric::paired_slope_lower.name, mean - half},
                {metric::paired_slope_upper.name, mean + half},
                {metric::paired_realizations.name, static_cast<double>(slopes.size())}};
            const Study& ps = points[g].study;
            if (ps.monte_carlo.estimator == "control_variate" && has_field(ps)) {
                const auto cv = paired_slope_control_variate(ps, slopes, sloped, ln_d, draws,
                                                             static_cast<int>(g * n_sizes));
                if (cv) {
                    pm.push_back({metric::paired_slope_cv_used.name, cv->used ? 1.0 : 0.0});
                    pm.push_back({metric::paired_slope_cv.name, cv->value});
                    pm.push_back({metric::paired_slope_cv_lower.name, cv->interval.lower});
                    pm.push_back({metric::paired_slope_cv_upper.name, cv->interval.upper});
                    pm.push_back(
                        {metric::paired_slope_cv_adjusted_r_squared.name, cv->adjusted_r_squared});
                }
            }
            for (std::size_t k = 0; k < n_sizes; ++k)
                for (const auto& m : pm) out[g * n_sizes + k].metrics.push_back(m);
        }
    }
    return out;
}

}  // namespace rftdem::uq
