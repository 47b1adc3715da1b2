#include "uq/report/multi_fidelity.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <stdexcept>

#include <fmt/format.h>

#include "uq/study/cells.hpp"

namespace rftdem::uq {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

double work(const RealizationRecord& r) {
    return static_cast<double>(r.steps) * std::max(1, r.bonds_total);
}

}  // namespace

std::filesystem::path low_fidelity_path(const std::filesystem::path& results) {
    std::filesystem::path out = results;
    out.replace_filename(results.stem().string() + ".low" + results.extension().string());
    return out;
}

std::string fidelity_difference(const Study& a, const Study& b) {
    if (a.study.seed != b.study.seed)
        return fmt::format("study.seed differs ({} and {})", a.study.seed, b.study.seed);
    if (a.monte_carlo.independent_streams != b.monte_carlo.independent_streams)
        return "monte_carlo.independent_streams differs";
    const FieldSection &f = a.field, &g = b.field;
    if (f.cov != g.cov) return fmt::format("field.cov differs ({} and {})", f.cov, g.cov);
    if (f.sof_m != g.sof_m) return "field.sof_m differs";
    if (f.kernel != g.kernel)
        return fmt::format("field.kernel differs ({} and {})", f.kernel, g.kernel);
    if (f.method != g.method)
        return fmt::format("field.method differs ({} and {})", f.method, g.method);
    if (f.variance_error != g.variance_error ||
        f.pointwise_variance_error != g.pointwise_variance_error)
        return "field.variance_error or field.pointwise_variance_error differs";
    if (f.properties != g.properties) return "field.properties differs";
    if (f.independent != g.independent) return "field.independent differs";
    if (f.bond_averaging != g.bond_averaging) return "field.bond_averaging differs";
    if (f.friction_angle_max_deg != g.friction_angle_max_deg)
        return "field.friction_angle_max_deg differs";
    const auto ca = study_cells(a), cb = study_cells(b);
    if (ca.size() != cb.size())
        return fmt::format("the studies have {} and {} cells", ca.size(), cb.size());
    for (std::size_t k = 0; k < ca.size(); ++k)
        if (ca[k].label != cb[k].label)
            return fmt::format("cell {} is '{}' in one and '{}' in the other", k, ca[k].label,
                               cb[k].label);
    return "";
}

std::vector<FidelityCell> multi_fidelity(const Study& high,
                                         const std::vector<RealizationRecord>& high_records,
                                         const Study& low,
                                         const std::vector<RealizationRecord>& low_records,
                                         const FidelityOptions& options) {
    if (const std::string why = fidelity_difference(high, low); !why.empty())
        throw std::invalid_argument(
            "the low-fidelity results cannot hold the same fields as the reference: " + why);
    using Key = std::pair<int, int>;  // cell, realization
    std::map<Key, const RealizationRecord*> hi, lo;
    for (const auto& r : high_records)
        if (r.failed_by_drop && r.crushing_strength_mpa > 0)
            hi[{r.sweep_point, r.realization}] = &r;
    for (const auto& r : low_records)
        if (r.failed_by_drop && r.crushing_strength_mpa > 0)
            lo[{r.sweep_point, r.realization}] = &r;

    std::vector<FidelityCell> out;
    for (const auto& cell : study_cells(high)) {
        FidelityCell c;
        c.label = cell.label;
        std::vector<double> y;
        std::vector<std::vector<double>> x, draws;
        double work_h = 0, work_l = 0, sec_h = 0, sec_l = 0, log_bias = 0;
        for (const auto& [key, r] : hi) {
            if (key.first != cell.index) continue;
            const auto it = lo.find(key);
            if (it == lo.end()) continue;
            y.push_back(r->crushing_strength_mpa);
            x.push_back({it->second->crushing_strength_mpa});
            work_h += work(*r);
            work_l += work(*it->second);
            sec_h += r->wall_seconds;
            sec_l += it->second->wall_seconds;
            log_bias += std::log(it->second->crushing_strength_mpa / r->crushing_strength_mpa);
        }
        for (const auto& [key, r] : lo)
            if (key.first == cell.index) draws.push_back({r->crushing_strength_mpa});
        const std::size_t n = y.size();
        if (n == 0 && draws.empty()) continue;  // a cell neither file has run
        if (n < 3)
            throw std::invalid_argument(fmt::format(
                "cell '{}': {} realization(s) crushed at both fidelities; at least 3 are needed",
                cell.label, n));
        if (draws.size() <= n)
            throw std::invalid_argument(
                fmt::format("cell '{}': {} low-fidelity crushes, no more than the {} pairs; the "
                            "low fidelity needs more realizations than the reference",
                            cell.label, draws.size(), n));
        c.pairs = static_cast<int>(n);
        c.low_crushes = static_cast<int>(draws.size());
        double mx = 0, my = 0;
        for (std::size_t k = 0; k < n; ++k) {
            mx += std::log(x[k][0]) / static_cast<double>(n);
            my += std::log(y[k]) / static_cast<double>(n);
        }
        double sxy = 0, sxx = 0, syy = 0;
        for (std::size_t k = 0; k < n; ++k) {
            const double dx = std::log(x[k][0]) - mx, dy = std::log(y[k]) - my;
            sxy += dx * dy;
            sxx += dx * dx;
            syy += dy * dy;
        }
        c.correlation = sxx > 0 && syy > 0 ? sxy / std::sqrt(sxx * syy) : kNaN;
        c.low_bias = std::exp(log_bias / static_cast<double>(n));
        c.cost_ratio = work_h > 0 ? work_l / work_h : kNaN;
        c.seconds_ratio = sec_h > 0 ? sec_l / sec_h : kNaN;
        c.high_seconds = sec_h / static_cast<double>(n);
        const double r2 = c.correlation * c.correlation, w = c.cost_ratio;
        if (std::isfinite(r2) && r2 < 1 && w > 0) {
            c.optimal_ratio = std::sqrt(r2 / (w * (1 - r2)));
            const double g = std::sqrt(1 - r2) + std::sqrt(w * r2);
            c.predicted_cost = g * g;
        } else {
            c.optimal_ratio = c.predicted_cost = kNaN;
        }
        ControlVariateSettings settings;
        settings.controls = {0};
        settings.column_names = {"low-fidelity strength"};
        settings.min_r_squared = -1;  // report the fit whatever it gives: the table shows rho
        settings.resamples = options.resamples;
        settings.confidence = options.confidence;
        settings.seed = options.seed + static_cast<std::uint64_t>(cell.index);
        c.fit = fit_control_variate(y, x, draws, settings);
        const double spent = static_cast<double>(n) + w * static_cast<double>(c.low_crushes);
        c.measured_saving = c.fit.used && std::isfinite(w)
                                ? static_cast<double>(n) * c.fit.strength_equivalent_crushes / spent
                                : kNaN;
        out.push_back(std::move(c));
    }
    return out;
}

std::string multi_fidelity_table(const std::vector<FidelityCell>& cells) {
    auto num = [](double v, const char* f = "{:.2f}") {
        return std::isfinite(v) ? fmt::format(fmt::runtime(f), v) : std::string("-");
    };
    auto interval = [&](double v, const ConfidenceInterval& iv, const char* f) {
        return fmt::format("{} [{}, {}]", num(v, f), num(iv.lower, f), num(iv.upper, f));
    };
    std::size_t w = 10;
    for (const auto& c : cells) w = std::max(w, c.label.size());
    std::string out = fmt::format(
        "multi-fidelity: the low-fidelity strength as the control variate (docs/model.md 5)\n"
        "{:<{}}  {:>5}  {:>5}  {:>6}  {:>6}  {:>6}  {:>7}  {:>26}  {:>26}  {:>22}  {:>22}  {:>9}  "
        "{:>6}  {:>9}  {:>8}\n",
        "cell", w, "n", "M", "rho", "bias", "w", "w (s)", "sigma_c plain [95 %] MPa",
        "sigma_c multi-fid. [95 %]", "m plain [95 %]", "m multi-fid. [95 %]", "worth s/m", "M/n*",
        "cost pred.", "saving");
    for (const auto& c : cells) {
        const auto& p = c.fit.plain;
        const auto& m = c.fit.controlled;
        out += fmt::format(
            "{:<{}}  {:>5}  {:>5}  {:>6}  {:>6}  {:>6}  {:>7}  {:>26}  {:>26}  {:>22}  {:>22}  "
            "{:>9}  {:>6}  {:>9}  {:>8}\n",
            c.label, w, c.pairs, c.low_crushes, num(c.correlation, "{:.3f}"),
            num(c.low_bias, "{:.3f}"), num(c.cost_ratio, "{:.3f}"), num(c.seconds_ratio, "{:.3f}"),
            interval(p.characteristic_strength, p.characteristic_strength_interval, "{:.2f}"),
            interval(m.characteristic_strength, m.characteristic_strength_interval, "{:.2f}"),
            interval(p.weibull_modulus, p.weibull_modulus_interval, "{:.2f}"),
            interval(m.weibull_modulus, m.weibull_modulus_interval, "{:.2f}"),
            fmt::format("{}/{}", num(c.fit.strength_equivalent_crushes, "{:.1f}"),
                        num(c.fit.modulus_equivalent_crushes, "{:.1f}")),
            num(c.optimal_ratio, "{:.1f}"), num(c.predicted_cost, "{:.3f}"),
            num(c.measured_saving, "{:.2f}x"));
    }
    return out +
           "(rho: correlation of ln sigma between the fidelities over the n pairs; bias: the low "
           "fidelity's\n geometric-mean strength ratio, which the estimate does not inherit; w: "
           "cost of a low-fidelity\n crush over a reference one, by work = steps x bonds (w (s): "
           "by wall seconds); worth: (plain width /\n multi-fidelity width)^2 for sigma_c and m, "
           "the plain crushes one reference crush is worth;\n M/n*: the low-fidelity crushes per "
           "reference crush at the least cost; cost pred.: the multi-\n fidelity cost over plain "
           "Monte Carlo's for the same variance of mean ln sigma at M/n*; saving:\n this run's, "
           "the plain cost for the same sigma_c interval over n + w M)\n";
}

}  // namespace rftdem::uq
