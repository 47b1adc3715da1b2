#pragma once
// The calibrated study file a calibration writes: the input study with the calibrated values,
// fresh seeds and the validation size (running it is the validation), and a header that says
// how it was made.
#include <filesystem>
#include <string>

#include "calibration/calibrate.hpp"

namespace rftdem::calibration {

struct CalibratedStudy {
    uq::Study study;                // what `rftdem run` on the written file runs: the validation
    std::string header;             // comment lines, each starting with '#'
    int crushes = 0;                // crushes the evaluations ran (an extension: only its new ones)
    double evaluation_seconds = 0;  // what the evaluations cost when they ran
};

struct Provenance {
    std::string command_study;       // the calibration study as the command named it
    std::string version;             // rftdem's version and revision
    std::string date;                // YYYY-MM-DD
    double search_seconds = 0;       // this invocation's search
    std::filesystem::path work_dir;  // where the history is written
};

// `out_path` names the file (its stem names the study and its results file); the seed moves by
// 1000003 so that the validation crushes fields no evaluation has seen.
CalibratedStudy calibrated_study(const uq::Study& input, const CalibrationOutcome& outcome,
                                 const std::filesystem::path& out_path,
                                 const Provenance& provenance);

// "value [lower, upper]" with three significant digits, as the history prints intervals.
std::string interval_text(double value, const uq::ConfidenceInterval& ci);

}  // namespace rftdem::calibration
