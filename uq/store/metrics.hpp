#pragma once
// The metrics rftdem writes beside a cell's statistics (/summary/sweep_points) and the study's
// (/summary/study), each declared once here with its unit and meaning. Code names a metric by
// its constant (metric::run_wall_seconds), never by a string of its own; the results file takes
// its units and descriptions from this catalogue. The control variate's metrics are declared by
// the statistics that make them (control_variate_metric_docs()).
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "uq/store/record.hpp"

namespace rftdem::uq {

struct Metric {
    const char* name;
    const char* unit;
    const char* description;
};

namespace metric {
// The run (the study's metrics).
inline constexpr Metric run_wall_seconds{"run.wall_seconds", "s", "wall time of this invocation"};
inline constexpr Metric run_total_wall_seconds{
    "run.total_wall_seconds", "s", "wall time of every invocation that worked on this file"};
inline constexpr Metric run_realizations_run{"run.realizations_run", "1",
                                             "realizations crushed by this invocation"};
inline constexpr Metric run_realizations_resumed{
    "run.realizations_resumed", "1", "realizations found in the file when this invocation began"};
inline constexpr Metric run_realizations_reused{
    "run.realizations_reused", "1", "realizations copied from the files of study.reuse"};
inline constexpr Metric run_ranks{"run.ranks", "1", "MPI ranks of this invocation"};
inline constexpr Metric run_threads_per_rank{"run.threads_per_rank", "1",
                                             "worker threads per rank"};
inline constexpr Metric run_stopped{"run.stopped", "1",
                                    "1 when the last invocation was stopped before its end"};
// The crushes of a cell.
inline constexpr Metric dem_mean_wall_seconds{"dem.mean_wall_seconds", "s",
                                              "mean wall time of a crush"};
inline constexpr Metric dem_mean_steps{"dem.mean_steps", "1", "mean DEM steps of a crush"};
inline constexpr Metric dem_min_time_step_s{"dem.min_time_step_s", "s",
                                            "smallest DEM time step used"};
inline constexpr Metric dem_unfailed_crushes{
    "dem.unfailed_crushes", "1", "crushes without a real failure (left out of the fits)"};
// The particles' fields of a cell.
inline constexpr Metric field_mean_weak_fraction{"field.mean_weak_fraction", "1",
                                                 "mean fraction of balls with coefficient <= 1"};
inline constexpr Metric field_min_coefficient{"field.min_coefficient", "1",
                                              "smallest ball coefficient over the realizations"};
inline constexpr Metric field_max_coefficient{"field.max_coefficient", "1",
                                              "largest ball coefficient over the realizations"};
inline constexpr Metric field_bounded_friction_bonds{
    "field.bounded_friction_bonds", "1",
    "bonds whose friction angle was capped, summed over the realizations"};
inline constexpr Metric field_statistics_of_modulus_field{
    "field.statistics_of_modulus_field", "1",
    "1 where the recorded field statistics are the modulus field's (independent fields, random "
    "modulus and strengths): they do not describe the strengths' fields"};
inline constexpr Metric field_crushed_mean_z{
    "field.crushed_mean_z", "1",
    "the crushed realizations' mean ln(mean ball coefficient) against its mean over the field "
    "draws, in standard errors of a mean of as many fields: the luck of the crushed fields"};
// The field factor of a cell.
inline constexpr Metric field_mean_variance_error{
    "field.mean_variance_error", "1", "field factor: mean relative variance error over the points"};
inline constexpr Metric field_max_pointwise_variance_error{
    "field.max_pointwise_variance_error", "1",
    "field factor: worst relative variance error at a point"};
inline constexpr Metric field_max_correlation_error{
    "field.max_correlation_error", "1", "field factor: worst absolute correlation error"};
inline constexpr Metric field_jitter{"field.jitter", "1",
                                     "field factor: diagonal added to the Cholesky factorisation"};
inline constexpr Metric field_modes{"field.modes", "1", "field factor: Karhunen-Loeve modes kept"};
inline constexpr Metric field_setup_seconds{"field.setup_seconds", "s",
                                            "field factor: set-up wall time"};
// The paired size effect of a study with several sizes.
inline constexpr Metric paired_slope{
    "size_effect.paired_slope", "1",
    "paired size-effect slope: mean over realizations of each one's slope of ln sigma on ln d "
    "across the sizes"};
inline constexpr Metric paired_slope_lower{"size_effect.paired_slope_lower", "1",
                                           "paired size-effect slope, lower end of its t interval"};
inline constexpr Metric paired_slope_upper{"size_effect.paired_slope_upper", "1",
                                           "paired size-effect slope, upper end of its t interval"};
inline constexpr Metric paired_realizations{
    "size_effect.paired_realizations", "1",
    "realizations with a failure at every size (the paired slope's sample)"};
inline constexpr Metric paired_slope_cv_used{
    "size_effect.paired_slope_cv_used", "1",
    "1 when the paired slope's control variate (the slopes of the field statistics) was used, 0 "
    "when it fell back to the plain mean"};
inline constexpr Metric paired_slope_cv{
    "size_effect.paired_slope_cv", "1",
    "paired size-effect slope, control-variate estimate (plain where it fell back)"};
inline constexpr Metric paired_slope_cv_lower{
    "size_effect.paired_slope_cv_lower", "1",
    "paired size-effect slope, control variate: lower end of its t interval"};
inline constexpr Metric paired_slope_cv_upper{
    "size_effect.paired_slope_cv_upper", "1",
    "paired size-effect slope, control variate: upper end of its t interval"};
inline constexpr Metric paired_slope_cv_adjusted_r_squared{
    "size_effect.paired_slope_cv_adjusted_r_squared", "1",
    "paired size-effect slope, control variate: adjusted R^2 of its regression"};
// The sequential Monte Carlo of a cell.
inline constexpr Metric mc_stop_rule{
    "mc.stop_rule", "1",
    "sequential Monte Carlo: 1 targets met, 2 largest N reached, 0 nothing to grow"};
inline constexpr Metric mc_checkpoint_realizations{
    "mc.checkpoint_realizations", "1",
    "sequential Monte Carlo: the checkpoint N the cell stopped at"};
}  // namespace metric

// Every metric of the catalogue above.
const std::vector<Metric>& metric_catalogue();

// The value of `m` among `values`, or `absent` where it is not there.
double value_of(const std::vector<NamedValue>& values, const Metric& m,
                double absent = std::numeric_limits<double>::quiet_NaN());
// Sets `m` among `values` (appended if absent).
void set_value(std::vector<NamedValue>& values, const Metric& m, double value);

// A metric's or a sweep coordinate's name as an HDF5 dataset name ('/' becomes '_').
std::string dataset_name(const std::string& name);
// The unit and description of a stored column: from the catalogue, the control variate's
// metrics, or (a sweep coordinate named after a study key) the key's unit from its suffix and
// "<fallback> <name>".
std::pair<std::string, std::string> unit_and_description(const std::string& name,
                                                         const char* fallback);

}  // namespace rftdem::uq
