// Calibration (docs/model.md 7.1): adjust the study's parameters until the simulated
// characteristic strength sigma_c and Weibull modulus m (least squares on the Weibull plot,
// the laboratory's estimator) match a target, with a Monte Carlo that grows as the search
// closes in, and a match counted only when the target lies inside the estimate's interval.
//
// Two routes (calibration.route):
// - "similarity" (default). Every law is linear in displacement with stress-based strengths,
//   so multiplying all moduli and strengths by s multiplies every force by s and leaves the
//   motion unchanged when the plate velocity is multiplied by sqrt(s): m does not depend on
//   s, sigma_c is proportional to it. The search is then one-dimensional: the listed scatter
//   variable (COV or SOF) is moved until m matches, s is set after every evaluation so that
//   sigma_c follows, and the chosen evaluation is finally rescaled so that sigma_c is on its
//   target exactly (the validation on fresh seeds then checks the result).
// - "strengths". NLopt over every listed variable (typically a strength level tying the
//   tensile strength and the cohesion, and the COV), moduli and plate velocity kept.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "calibration/section.hpp"
#include "uq/run/console.hpp"
#include "uq/store/record.hpp"
#include "uq/store/results_store.hpp"
#include "calibration/section.hpp"
#include "uq/study/study.hpp"

namespace rftdem::calibration {

// What one Monte Carlo evaluation gives the search.
struct Statistics {
    static constexpr double nan = std::numeric_limits<double>::quiet_NaN();
    double characteristic_strength_mpa = nan;  // sigma_c, least squares (docs/model.md 5)
    double weibull_modulus = nan;              // m, least squares
    uq::ConfidenceInterval strength_interval;  // bootstrap, the study's confidence level
    uq::ConfidenceInterval modulus_interval;
    double mle_weibull_modulus = nan;  // reported beside the least-squares m
    double mle_characteristic_strength_mpa = nan;
    int realizations = 0;
    double seconds = 0;     // what this evaluation's own crushes cost
    int extended_from = 0;  // realizations taken over from an earlier, smaller evaluation
};

// Runs one study and returns its statistics; `evaluation` numbers the calls from 0.
using Simulator = std::function<Statistics(const uq::Study& study, int evaluation)>;

struct Evaluation {
    int stage = 0;  // index into calibration.stage_realizations
    int realizations = 0;
    std::vector<double> variables;  // calibration.parameters, in the unit of each first key
    double scale = 1;  // similarity factor on moduli and strengths (1: route strengths)
    Statistics statistics;
    double objective = 0;          // (sigma_c/target - 1)^2 + (m/target - 1)^2
    bool strength_inside = false;  // target sigma_c inside its interval
    bool modulus_inside = false;   // target m inside its interval
    bool met = false;              // both inside and both misfits within calibration.tolerance
    // >= 0: not run, but evaluation `rescaled_from` of the history with its scale multiplied so
    // that sigma_c is on target (route similarity; see rescaled()).
    int rescaled_from = -1;
};

struct CalibrationOutcome {
    std::vector<Evaluation> history;
    Evaluation best;         // the chosen evaluation of the last stage reached (route
                             // similarity: rescaled, see Evaluation::rescaled_from)
    uq::Study calibrated;    // the input study with the best parameters applied
    bool converged = false;  // `best` is in the last stage and meets both targets
    std::string stop_reason;
    std::string changes;  // what the route changed, key by key
};

// Checks that a study can be calibrated (no sweeps, one particle size, a field when m is a
// target). Throws uq::StudyError naming the key.
void validate_calibration_study(const uq::Study& study);

// The calibration. Throws std::runtime_error if the simulator or NLopt fails (with the
// simulator's own message).
CalibrationOutcome calibrate(const uq::Study& study, const Simulator& simulate,
                             uq::Console* console = nullptr);

// The study with calibration variable values applied (tied keys follow the first key's
// relative change) and, for scale != 1, the similarity scaling of moduli, strengths and
// plate velocity.
uq::Study apply_variables(const uq::Study& base, const std::vector<double>& variables,
                          double scale = 1);

// Evaluation `e` (history index `index`) carried to the scale that puts sigma_c on its target:
// by the similarity every strength is proportional to s with the motion unchanged, so sigma_c,
// its interval and the ML sigma_c are multiplied by target / sigma_c and m is unchanged.
// Judged anew against the targets.
Evaluation rescaled(const Evaluation& e, const CalibrationSection& c, int index);

// The keys the similarity scaling multiplies by s (the plate velocity takes sqrt(s)).
const std::vector<std::string>& similarity_keys();

// The objective: squared relative misfits of sigma_c and m.
double objective(const CalibrationSection& target, const Statistics& s);

// Maps between the unit cube and parameter values (log scale for positive bounds).
double to_parameter(double u, double lower, double upper);
double to_unit(double value, double lower, double upper);

// The history as CSV (a header line, one row per entry of `history`).
std::string history_csv(const uq::Study& study, const std::vector<Evaluation>& history);

// The history as an HDF5 table (uq::write_table_file): one row per evaluation, then the
// result (`best`) as the last row; the route, stop reason and changes as attributes.
uq::TableFile history_table(const uq::Study& study, const CalibrationOutcome& outcome);

}  // namespace rftdem::calibration
