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

// The file name of an evaluation of `study` (`unsized`: the same with one realization) with n
// realizations in work_dir: eval-<S>-n<n>.h5, S the stable hash of unsized's keys that differ
// from their defaults; or, if a file of other runs already has that name (made before a default
// changed), eval-<S>-<another hash>-n<n>.h5 (one found that holds this point, else the hash of
// the full study text). When the file does not exist yet, it starts as a copy of the best file
// of the same point under another of these names or the earlier one (eval-<hash of the full
// text>-n<m>.h5): one with m = n (a replay, or an interrupted evaluation to resume), else the
// largest finished one with m < n, for which extended_from = m and earlier_seconds = its stored
// run time. A file "of the same point" is one whose stored study run_study() would resume.
// Rank 0 looks at the files; every rank gets the name.
std::string evaluation_file(const std::filesystem::path& work_dir, const uq::Study& study,
                            const uq::Study& unsized, int n, int& extended_from,
                            double& earlier_seconds, uq::Transport* transport);

// Each evaluation runs uq::run_study into work_dir/evaluation_file(...), so an
// interrupted calibration re-run with the same inputs resumes every finished evaluation
// (the optimiser's path is deterministic given the same objective values). Under MPI every
// rank gets the statistics, so all ranks follow the same optimiser path.
Simulator monte_carlo_simulator(const uq::RunOptions& options,
                                const std::filesystem::path& work_dir);

}  // namespace rftdem::calibration
