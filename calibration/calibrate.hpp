// Calibration (MODEL.md 7.1): NLopt adjusts the study's listed parameters (mean bond
// properties, and where asked COV or SOF) until the simulated characteristic strength and
// Weibull modulus match a target; then validates the result on fresh seeds.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "uq/console.hpp"
#include "uq/record.hpp"
#include "uq/study.hpp"

namespace rftdem::calibration {

// What a simulation gives the optimiser: sigma_c (MPa) and m of one study.
struct Statistics {
    double characteristic_strength_mpa = 0;
    double weibull_modulus = 0;
};

// Runs one study and returns its statistics; `evaluation` numbers the calls from 0.
using Simulator = std::function<Statistics(const uq::Study& study, int evaluation)>;

struct Evaluation {
    std::vector<double> parameters;  // in the units of their keys
    Statistics statistics;
    double objective = 0;            // (sigma_c/target - 1)^2 + (m/target - 1)^2
};

struct CalibrationOutcome {
    std::vector<Evaluation> history;
    Evaluation best;
    uq::Study calibrated;            // the input study with the best parameters
    bool converged = false;          // both relative errors within calibration.tolerance
    std::string stop_reason;
};

// Checks that a study can be calibrated (no sweeps, one particle size, a field when the
// Weibull modulus is a target). Throws uq::StudyError naming the key.
void validate_calibration_study(const uq::Study& study);

// The optimisation. Parameters are searched in [0, 1] per axis, mapped to [lower, upper]
// on a log scale when both bounds are positive (strengths and moduli span decades),
// linearly otherwise. Throws std::runtime_error if NLopt fails.
CalibrationOutcome calibrate(const uq::Study& study, const Simulator& simulate,
                             uq::Console* console = nullptr);

// The objective of MODEL.md 7.1: squared relative misfits of sigma_c and m.
double objective(const uq::CalibrationSection& target, const Statistics& s);

// Maps between the unit cube and parameter values.
double to_parameter(double u, double lower, double upper);
double to_unit(double value, double lower, double upper);

}  // namespace rftdem::calibration
