// The real simulator for calibration: a Monte Carlo run of the study through uq.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>

#include "calibration/calibrate.hpp"
#include "uq/run/runner.hpp"

namespace rftdem::calibration {

// A 64-bit FNV-1a hash of a text, identical on every platform.
std::uint64_t stable_hash(const std::string& text);

// Each evaluation runs uq::run_study into work_dir/eval-<stable hash of its study text>.h5, so an
// interrupted calibration re-run with the same inputs resumes every finished evaluation
// (the optimiser's path is deterministic given the same objective values). Under MPI every
// rank gets the statistics, so all ranks follow the same optimiser path.
Simulator monte_carlo_simulator(const uq::RunOptions& options,
                                const std::filesystem::path& work_dir);

}  // namespace rftdem::calibration
