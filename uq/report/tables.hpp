#pragma once
// The text tables of `rftdem run` and `rftdem report`: the summary, its notes, the control
// variate, the paired costs and the numerical errors, from the per-cell summaries.
#include <string>
#include <vector>

#include "uq/store/record.hpp"
#include "uq/study/study.hpp"

namespace rftdem::uq {

// The summary table printed at the end of a run and by `rftdem report`.
std::string summary_table(const std::vector<SweepPointSummary>& summaries);
// Warnings about the summaries: crushes without failure, too few failures for intervals.
std::vector<std::string> summary_notes(const std::vector<SweepPointSummary>& summaries);
// The cells whose real failures are too few for a Weibull fit (or, homogeneous, for a strength).
std::vector<std::string> cells_without_fit(const Study& study,
                                           const std::vector<SweepPointSummary>& summaries);

// The control-variate estimates beside the plain moments, per cell that has them ("" if none).
std::string control_variate_table(const std::vector<SweepPointSummary>& summaries);

// Each sweep point against a reference sweep point on the same realizations (paired streams):
// the geometric-mean strength ratio with its t interval, the largest single deviation, the
// seconds and steps per crush. What a knob (plate velocity, time step, stopping rule) costs
// and what bias it buys. Throws std::invalid_argument for a reference out of range.
std::string cost_table(const Study& study, const std::vector<RealizationRecord>& records,
                       int reference = 0);

// Error against run time per sweep point: field truncation or jitter, Monte Carlo interval
// widths, DEM steps and seconds per realization.
std::string error_table(const std::vector<SweepPointSummary>& summaries);

}  // namespace rftdem::uq
