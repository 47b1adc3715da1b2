#include "uq/store/record.hpp"

namespace rftdem::uq {

const FieldColumns<RealizationRecord>& realization_columns() {
    using R = RealizationRecord;
    static const FieldColumns<R> columns{
        {
            {"sweep_point", "1", "index of the sweep point",
             [](R& r) -> int& { return r.sweep_point; }},
            {"realization", "1", "index of the realization within the study",
             [](R& r) -> int& { return r.realization; }},
            {"bonds_total", "1", "parallel bonds at the start",
             [](R& r) -> int& { return r.bonds_total; }},
            {"bonds_broken_tension", "1", "bonds broken in tension up to failure",
             [](R& r) -> int& { return r.bonds_broken_tension; }},
            {"bonds_broken_shear", "1", "bonds broken in shear up to failure",
             [](R& r) -> int& { return r.bonds_broken_shear; }},
        },
        {
            {"seed", "1",
             "seed of the cell's random streams; the realization draws stream (seed, realization)",
             [](R& r) -> std::uint64_t& { return r.seed; }},
            {"field_weak_count", "1", "balls with random-field coefficient <= 1",
             [](R& r) -> std::uint64_t& { return r.field.weak_count; }},
            {"field_bounded_friction_bonds", "1",
             "bonds whose scaled friction angle was capped at its maximum",
             [](R& r) -> std::uint64_t& { return r.field.bounded_friction_bonds; }},
        },
        {
            {"steps", "1", "DEM time steps run", [](R& r) -> std::int64_t& { return r.steps; }},
        },
        {
            {"diameter_m", "m", "particle diameter d",
             [](R& r) -> double& { return r.diameter_m; }},
            {"crushing_force_n", "N", "crushing force F_p, peak plate force before failure",
             [](R& r) -> double& { return r.crushing_force_n; }},
            {"crushing_strength_mpa", "MPa", "crushing strength sigma = F_p / d^2",
             [](R& r) -> double& { return r.crushing_strength_mpa; }},
            {"displacement_at_peak_m", "m", "plate displacement at the peak force",
             [](R& r) -> double& { return r.displacement_at_peak_m; }},
            {"field_mean", "1", "mean of the random-field coefficient over the particle",
             [](R& r) -> double& { return r.field.mean; }},
            {"field_cov", "1", "coefficient of variation of the random-field coefficient",
             [](R& r) -> double& { return r.field.cov; }},
            {"field_min", "1", "minimum of the random-field coefficient",
             [](R& r) -> double& { return r.field.min; }},
            {"field_max", "1", "maximum of the random-field coefficient",
             [](R& r) -> double& { return r.field.max; }},
            {"field_weak_fraction", "1", "fraction of balls with coefficient <= 1",
             [](R& r) -> double& { return r.field.weak_fraction; }},
            {"time_step_s", "s", "DEM time step (the smallest used)",
             [](R& r) -> double& { return r.time_step_s; }},
            {"wall_seconds", "s", "wall-clock time of the realization",
             [](R& r) -> double& { return r.wall_seconds; }},
        },
        {
            {"failed_by_drop", "1",
             "1: a real failure by a force drop (docs/model.md 5); 0: stopped at the displacement "
             "or step limit",
             [](R& r) -> bool& { return r.failed_by_drop; }},
        },
    };
    return columns;
}

const FieldColumns<BreakRecord>& break_columns() {
    using B = BreakRecord;
    static const FieldColumns<B> columns{
        {},
        {},
        {
            {"break_step", "1", "time step of the break",
             [](B& b) -> std::int64_t& { return b.step; }},
        },
        {
            {"break_time_s", "s", "simulated time of the break",
             [](B& b) -> double& { return b.time_s; }},
            {"break_plate_displacement_m", "m",
             "plate travel when the bond broke (velocity x time)",
             [](B& b) -> double& { return b.plate_displacement_m; }},
            {"break_x_m", "m",
             "contact point of the broken bond, x, particle frame (centre at the origin)",
             [](B& b) -> double& { return b.x_m; }},
            {"break_y_m", "m", "contact point of the broken bond, y, particle frame",
             [](B& b) -> double& { return b.y_m; }},
            {"break_z_m", "m",
             "contact point of the broken bond, z (the loading axis, up), particle frame",
             [](B& b) -> double& { return b.z_m; }},
            {"break_coefficient", "1",
             "the broken bond's random-field coefficient (1: homogeneous)",
             [](B& b) -> double& { return b.coefficient; }},
        },
        {
            {"break_tension", "1", "1: broke in tension; 0: in shear (docs/model.md 2)",
             [](B& b) -> bool& { return b.tension; }},
        },
    };
    return columns;
}

const FieldColumns<FieldDrawRecord>& field_draw_columns() {
    using D = FieldDrawRecord;
    static const FieldColumns<D> columns{
        {
            {"sweep_point", "1", "index of the sweep point (the cell)",
             [](D& d) -> int& { return d.sweep_point; }},
            {"realization", "1", "index of the realization whose field was drawn",
             [](D& d) -> int& { return d.realization; }},
        },
        {},
        {},
        {
            {"mean", "1", "mean ball coefficient of the particle",
             [](D& d) -> double& { return d.mean; }},
            {"min", "1", "smallest ball coefficient of the particle",
             [](D& d) -> double& { return d.min; }},
            {"low_mean", "1", "mean coefficient of the particle's weakest 5 % of balls",
             [](D& d) -> double& { return d.low_mean; }},
            {"cap_mean", "1",
             "mean coefficient of the balls with |z| >= d/4 (the caps under the plates)",
             [](D& d) -> double& { return d.cap_mean; }},
        },
        {},
    };
    return columns;
}

const std::vector<SummaryColumn<int>>& summary_int_columns() {
    static const std::vector<SummaryColumn<int>> columns{
        {"sweep_point", "1", "index of the sweep point",
         [](SweepPointSummary& s) -> int& { return s.sweep_point; }},
        {"realizations", "1", "realizations the statistics were computed from",
         [](SweepPointSummary& s) -> int& { return s.realizations; }},
        {"bootstrap_resamples", "1", "bootstrap resamples requested",
         [](SweepPointSummary& s) -> int& { return s.intervals.resamples; }},
        {"bootstrap_resamples_used", "1", "bootstrap resamples with a Weibull fit",
         [](SweepPointSummary& s) -> int& { return s.intervals.resamples_used; }},
    };
    return columns;
}

const std::vector<SummaryColumn<double>>& summary_double_columns() {
    static const std::vector<SummaryColumn<double>> columns{
        {"diameter_m", "m", "particle diameter d",
         [](SweepPointSummary& s) -> double& { return s.diameter_m; }},
        {"mean_crushing_strength_mpa", "MPa", "mean crushing strength",
         [](SweepPointSummary& s) -> double& { return s.mean_crushing_strength_mpa; }},
        {"sd_crushing_strength_mpa", "MPa", "standard deviation of the crushing strength",
         [](SweepPointSummary& s) -> double& { return s.sd_crushing_strength_mpa; }},
        {"lsq_weibull_modulus", "1", "Weibull modulus m, least squares (docs/model.md 5)",
         [](SweepPointSummary& s) -> double& { return s.lsq.weibull_modulus; }},
        {"lsq_characteristic_strength_mpa", "MPa", "characteristic strength sigma_c, least squares",
         [](SweepPointSummary& s) -> double& { return s.lsq.characteristic_strength; }},
        {"lsq_r_squared", "1", "R^2 of the least-squares Weibull plot",
         [](SweepPointSummary& s) -> double& { return s.lsq.r_squared; }},
        {"mle_weibull_modulus", "1", "Weibull modulus m, maximum likelihood",
         [](SweepPointSummary& s) -> double& { return s.mle.weibull_modulus; }},
        {"mle_characteristic_strength_mpa", "MPa", "characteristic strength, maximum likelihood",
         [](SweepPointSummary& s) -> double& { return s.mle.characteristic_strength; }},
        {"bootstrap_confidence", "1", "confidence level of the bootstrap intervals",
         [](SweepPointSummary& s) -> double& { return s.intervals.confidence; }},
        {"lsq_weibull_modulus_lower", "1", "bootstrap interval of the LSQ m, lower end",
         [](SweepPointSummary& s) -> double& { return s.intervals.lsq_weibull_modulus.lower; }},
        {"lsq_weibull_modulus_upper", "1", "bootstrap interval of the LSQ m, upper end",
         [](SweepPointSummary& s) -> double& { return s.intervals.lsq_weibull_modulus.upper; }},
        {"lsq_characteristic_strength_mpa_lower", "MPa", "bootstrap interval of the LSQ sigma_c",
         [](SweepPointSummary& s) -> double& {
             return s.intervals.lsq_characteristic_strength.lower;
         }},
        {"lsq_characteristic_strength_mpa_upper", "MPa", "bootstrap interval of the LSQ sigma_c",
         [](SweepPointSummary& s) -> double& {
             return s.intervals.lsq_characteristic_strength.upper;
         }},
        {"mle_weibull_modulus_lower", "1", "bootstrap interval of the MLE m, lower end",
         [](SweepPointSummary& s) -> double& { return s.intervals.mle_weibull_modulus.lower; }},
        {"mle_weibull_modulus_upper", "1", "bootstrap interval of the MLE m, upper end",
         [](SweepPointSummary& s) -> double& { return s.intervals.mle_weibull_modulus.upper; }},
        {"mle_characteristic_strength_mpa_lower", "MPa", "bootstrap interval of the MLE sigma_c",
         [](SweepPointSummary& s) -> double& {
             return s.intervals.mle_characteristic_strength.lower;
         }},
        {"mle_characteristic_strength_mpa_upper", "MPa", "bootstrap interval of the MLE sigma_c",
         [](SweepPointSummary& s) -> double& {
             return s.intervals.mle_characteristic_strength.upper;
         }},
    };
    return columns;
}

const std::vector<SizeEffectColumn>& size_effect_columns() {
    static const std::vector<SizeEffectColumn> columns{
        {"size_effect_slope", "1", "slope b of ln sigma_c = a + b ln d",
         [](SizeEffectFit& f) -> double& { return f.slope; }},
        {"size_effect_intercept", "1", "intercept a of ln sigma_c = a + b ln d",
         [](SizeEffectFit& f) -> double& { return f.intercept; }},
        {"size_effect_slope_standard_error", "1", "standard error of b (NaN for 2 sizes)",
         [](SizeEffectFit& f) -> double& { return f.slope_standard_error; }},
        {"size_effect_slope_lower", "1", "t interval of b, lower end (NaN for 2 sizes)",
         [](SizeEffectFit& f) -> double& { return f.slope_interval.lower; }},
        {"size_effect_slope_upper", "1", "t interval of b, upper end (NaN for 2 sizes)",
         [](SizeEffectFit& f) -> double& { return f.slope_interval.upper; }},
        {"size_effect_confidence", "1", "confidence level of the t interval of b",
         [](SizeEffectFit& f) -> double& { return f.confidence; }},
        {"size_effect_r_squared", "1", "R^2 of the size-effect fit",
         [](SizeEffectFit& f) -> double& { return f.r_squared; }},
    };
    return columns;
}

}  // namespace rftdem::uq
