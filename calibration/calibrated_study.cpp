#include "calibration/calibrated_study.hpp"

#include <fmt/format.h>

namespace rftdem::calibration {

std::string interval_text(double value, const uq::ConfidenceInterval& ci) {
    return fmt::format("{:.3g} [{:.3g}, {:.3g}]", value, ci.lower, ci.upper);
}

CalibratedStudy calibrated_study(const uq::Study& input, const CalibrationOutcome& outcome,
                                 const std::filesystem::path& out_path,
                                 const Provenance& provenance) {
    const auto& c = section(input);
    CalibratedStudy out;
    for (const auto& e : outcome.history) {
        out.crushes += e.realizations - e.statistics.extended_from;
        out.evaluation_seconds += e.statistics.seconds;
    }
    uq::Study& calibrated = out.study;
    calibrated = outcome.calibrated;
    calibrated.study.name = out_path.stem().string();
    calibrated.study.output = out_path.stem().string() + ".h5";
    calibrated.study.seed = input.study.seed + 1000003;
    calibrated.monte_carlo.realizations =
        c.validation_realizations > 0 ? c.validation_realizations : outcome.best.realizations;
    const auto& b = outcome.best.statistics;
    std::string rescale_note;
    if (outcome.best.rescaled_from >= 0) {
        const auto& run_e =
            outcome.history.at(static_cast<std::size_t>(outcome.best.rescaled_from));
        rescale_note = fmt::format(
            " (evaluation {}, run at s = {:.5g} with sigma_c = {:.2f} MPa, carried by the "
            "similarity to s = {:.5g})",
            outcome.best.rescaled_from, run_e.scale, run_e.statistics.characteristic_strength_mpa,
            outcome.best.scale);
    }
    out.header = fmt::format(
        "# Calibrated parameter set, written by `rftdem calibrate {}` ({}) on {}.\n"
        "# Route '{}', {} evaluation(s), {} crushes of the {} mm particle, {:.0f} s of evaluations "
        "({:.0f} s in this invocation); {}.\n"
        "# Final evaluation (N = {}, seed {}): sigma_c = {} MPa (target {}), m = {} (target {}), "
        "ML m = {:.3g}{}.\n"
        "# Changed: {}.\n"
        "# Running this file is the validation on fresh seeds (seed {}, N = {}).\n"
        "# The history of every evaluation: {} and {}\n",
        provenance.command_study, provenance.version, provenance.date, c.route,
        outcome.history.size(), out.crushes, input.specimen.diameters_mm.front(),
        out.evaluation_seconds, provenance.search_seconds, outcome.stop_reason,
        outcome.best.realizations, input.study.seed,
        interval_text(b.characteristic_strength_mpa, b.strength_interval), c.target_strength_mpa,
        interval_text(b.weibull_modulus, b.modulus_interval), c.target_weibull_modulus,
        b.mle_weibull_modulus, rescale_note, outcome.changes, calibrated.study.seed,
        calibrated.monte_carlo.realizations, (provenance.work_dir / "history.csv").string(),
        (provenance.work_dir / "calibration.h5").string());
    return out;
}

}  // namespace rftdem::calibration
