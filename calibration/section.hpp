#pragma once
// The [calibration] section of a study file (docs/model.md 7.1), owned here: its values, its
// keys (declared into the study schema by declare_section()) and the checks between them.
#include <cstdint>
#include <string>
#include <vector>

#include "uq/study/study.hpp"

namespace rftdem::calibration {

// Route "similarity": search the one listed variable that sets the scatter (COV or SOF) until m
// matches, then scale every modulus and strength by one factor (and the plate velocity by its
// square root) to match sigma_c. Route "strengths": NLopt over the listed variables (a level
// variable tying the strengths, and the COV), moduli kept. A variable "a+b" ties keys: a takes
// the value, b moves by the same factor.
struct CalibrationSection {
    double target_strength_mpa = 46.37;
    double target_weibull_modulus = 2.45;
    std::string route = "similarity";
    std::vector<std::string> parameters{"field.cov"};
    std::vector<double> lower{0.05};
    std::vector<double> upper{2.0};
    // Realizations per stage: the search starts cheap and ends with the last count.
    std::vector<double> stage_realizations{12, 30, 60};
    std::string algorithm = "LN_BOBYQA";
    std::int64_t max_evaluations = 12;
    // Largest accepted relative misfit of sigma_c and m; must not be finer than the last
    // stage can resolve (the 95 % half-width of the least-squares m, about 1.9/sqrt(N)).
    double tolerance = 0.3;
    std::int64_t validation_realizations = 60;
    std::string output;    // calibrated study file (default: <stem>-calibrated.toml)
    std::string work_dir;  // evaluations and history (default: <stem>-calibration/)
};

// Declares [calibration] to the study schema (its keys after uq's own, its checks after uq's);
// call once before the first study is parsed. A program that never declares it refuses a
// [calibration] table as an unknown section.
void declare_section();

// The study's [calibration] (its defaults where the study has none).
const CalibrationSection& section(const uq::Study& study);
CalibrationSection& section(uq::Study& study);
// Back to the defaults (a study file written without calibration settings).
void clear_section(uq::Study& study);

}  // namespace rftdem::calibration
