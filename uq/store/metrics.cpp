// The metric catalogue (metrics.hpp) and the units and descriptions of stored columns.
#include "uq/store/metrics.hpp"

#include "uq/stats/control_variate.hpp"

#include <algorithm>
#include <map>
#include <stdexcept>

namespace rftdem::uq {

const std::vector<Metric>& metric_catalogue() {
    using namespace metric;
    static const std::vector<Metric> all{
        run_wall_seconds,
        run_total_wall_seconds,
        run_realizations_run,
        run_realizations_resumed,
        run_realizations_reused,
        run_ranks,
        run_threads_per_rank,
        run_stopped,
        dem_mean_wall_seconds,
        dem_mean_steps,
        dem_min_time_step_s,
        dem_unfailed_crushes,
        field_mean_weak_fraction,
        field_min_coefficient,
        field_max_coefficient,
        field_bounded_friction_bonds,
        field_statistics_of_modulus_field,
        field_crushed_mean_z,
        field_mean_variance_error,
        field_max_pointwise_variance_error,
        field_max_correlation_error,
        field_jitter,
        field_modes,
        field_setup_seconds,
        paired_slope,
        paired_slope_lower,
        paired_slope_upper,
        paired_realizations,
        paired_slope_cv_used,
        paired_slope_cv,
        paired_slope_cv_lower,
        paired_slope_cv_upper,
        paired_slope_cv_adjusted_r_squared,
        mc_stop_rule,
        mc_checkpoint_realizations,
    };
    return all;
}

double value_of(const std::vector<NamedValue>& values, const Metric& m, double absent) {
    for (const auto& v : values)
        if (v.name == m.name) return v.value;
    return absent;
}

void set_value(std::vector<NamedValue>& values, const Metric& m, double value) {
    for (auto& v : values)
        if (v.name == m.name) {
            v.value = value;
            return;
        }
    values.push_back({m.name, value});
}

std::string dataset_name(const std::string& name) {
    if (name.empty()) throw std::invalid_argument("ResultsStore: empty coordinate or metric name");
    std::string cleaned = name;
    std::replace(cleaned.begin(), cleaned.end(), '/', '_');
    if (cleaned == "." || cleaned == "..") cleaned = "_";
    return cleaned;
}

std::pair<std::string, std::string> unit_and_description(const std::string& name,
                                                         const char* fallback) {
    // The sweep coordinates rftdem writes under names of their own.
    static const std::map<std::string, std::pair<std::string, std::string>> coordinates{
        {"diameter_mm", {"mm", "particle diameter d"}},
        {"field.cov", {"1", "coefficient of variation of the random field (sweep coordinate)"}},
        {"field.sof_m", {"m", "scale of fluctuation of the random field (sweep coordinate)"}},
    };
    if (auto it = coordinates.find(name); it != coordinates.end()) return it->second;
    for (const auto& m : metric_catalogue())
        if (name == m.name) return {m.unit, m.description};
    for (const auto& d : control_variate_metric_docs())
        if (dataset_name(d.name) == name || d.name == name) return {d.unit, d.description};
    auto ends = [&](const char* suffix) {
        const std::string s(suffix);
        return name.size() > s.size() && name.compare(name.size() - s.size(), s.size(), s) == 0;
    };
    const std::string what = std::string(fallback) + " " + name;
    if (ends("_m")) return {"m", what};
    if (ends("_mm")) return {"mm", what};
    if (ends("_pa")) return {"Pa", what};
    if (ends("_m_per_s")) return {"m/s", what};
    if (ends("_s") || ends("_seconds")) return {"s", what};
    if (ends("_deg")) return {"deg", what};
    return {"1", what};
}

}  // namespace rftdem::uq
