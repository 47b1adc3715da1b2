#pragma once
// Internal to uq/run/: one pass of a study (runner.cpp), which the sequential Monte Carlo of
// run_study (sequential.cpp) repeats with growing caps.
#include <vector>

#include "uq/run/runner.hpp"

namespace rftdem::uq::run_detail {

// Runs what is missing of each cell below its cap (caps by cell; empty: the study's own
// number), stores it, and summarises the capped records.
StudyOutcome run_pass(const Study& study, const RunOptions& options, const std::vector<int>& caps);

}  // namespace rftdem::uq::run_detail
