#pragma once
// The statistics of a study's records, cell by cell (docs/model.md 5): what the summary tables,
// the results file's /summary and the sequential Monte Carlo's stopping rule read.
#include <cstddef>
#include <string>
#include <vector>

#include "uq/store/record.hpp"
#include "uq/study/cells.hpp"
#include "uq/study/study.hpp"

namespace rftdem::uq {

// Fewest real failures for which a cell gets bootstrap intervals.
inline constexpr std::size_t kMinForIntervals = 5;
// Below this many the summary says the intervals are approximate.
inline constexpr int kFewRealizations = 10;

// Statistics of each cell from its records (Weibull LSQ and MLE with bootstrap intervals,
// size effect across the sizes of each grid point).
// `caps` (indexed by cell, optional): only realizations below a cell's cap count, so that a
// sequential run judges each checkpoint on the first N_k realizations whatever the file holds.
// `draws`: the field draws of the control-variate estimator (used where the cell's study asks
// for it; its summary then carries the cv.* and moments.* metrics).
std::vector<SweepPointSummary> summarize(const Study& study,
                                         const std::vector<RealizationRecord>& records,
                                         const std::vector<int>& caps = {},
                                         const std::vector<FieldDrawRecord>& draws = {});

}  // namespace rftdem::uq
