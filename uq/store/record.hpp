// What a study records: one RealizationRecord per crushed particle, one SweepPointSummary per
// point of the sweep. Plain structs; uq/store/results_store.hpp stores them in HDF5.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "uq/stats/named_value.hpp"
#include "uq/stats/size_effect.hpp"
#include "uq/stats/weibull.hpp"

namespace rftdem::uq {

// Statistics of the random-field coefficient over the particle's bonds (docs/model.md 7.5).
struct FieldSummary {
    double mean = 1, cov = 0, min = 1, max = 1;
    double weak_fraction = 0;      // fraction of "weak" balls, coefficient <= 1
    std::uint64_t weak_count = 0;  // their number
    // bonds whose field-scaled friction angle was capped at field.friction_angle_max_deg
    std::uint64_t bounded_friction_bonds = 0;
};

// One broken bond of a crush (the crack record): when, where, how, and how strong the field made
// it.
struct BreakRecord {
    std::int64_t step = 0;
    double time_s = 0;
    double plate_displacement_m = 0;   // plate travel when it broke (velocity x time)
    double x_m = 0, y_m = 0, z_m = 0;  // contact point, particle frame (centre at the origin, z up)
    bool tension = false;              // false: shear
    double coefficient = 1;            // the bond's field coefficient (1: homogeneous)
};

struct RealizationRecord {
    int sweep_point = 0;
    int realization = 0;
    std::uint64_t seed = 0;  // of this realization's random stream
    double diameter_m = 0;
    double crushing_force_n = 0;       // F_p, peak plate force before failure (docs/model.md 5)
    double crushing_strength_mpa = 0;  // sigma = F_p / d^2
    double displacement_at_peak_m = 0;
    int bonds_total = 0, bonds_broken_tension = 0, bonds_broken_shear = 0;
    FieldSummary field;
    double time_step_s = 0;
    std::int64_t steps = 0;
    double wall_seconds = 0;
    bool failed_by_drop = true;  // false: stopped by the displacement limit
    // Down-sampled force-displacement curve; both the same length (may be empty).
    std::vector<double> curve_displacement_m, curve_force_n;
    // Every bond break, in order (empty when output.breaks is off).
    std::vector<BreakRecord> breaks;
};

// One field draw of one cell for the control-variate estimator (uq/stats/control_variate.hpp): the
// cheap statistics of the particle's field in realization `realization`, with no crush. A
// crushed realization has its draw too (the same stream gives the same field).
struct FieldDrawRecord {
    int sweep_point = 0;
    int realization = 0;
    double mean = 1, min = 1, low_mean = 1, cap_mean = 1;  // see control_statistic_names()
    std::vector<double> statistics() const { return {mean, min, low_mean, cap_mean}; }
};

// The record's scalar fields, listed once: their names (the HDF5 column names and the keys of
// the machine-readable reports), units, descriptions and access. The results store, the MPI
// codec and the reports all go through these lists, so a field added here reaches all of
// them. A column of type T reads and writes the field through `field`.
template <class T, class Record>
struct FieldColumn {
    const char* name;
    const char* unit;  // "1" for dimensionless
    const char* description;
    T& (*field)(Record&);
    const T& get(const Record& r) const { return field(const_cast<Record&>(r)); }
};

template <class Record>
struct FieldColumns {
    std::vector<FieldColumn<int, Record>> i32;
    std::vector<FieldColumn<std::uint64_t, Record>> u64;
    std::vector<FieldColumn<std::int64_t, Record>> i64;
    std::vector<FieldColumn<double, Record>> f64;
    std::vector<FieldColumn<bool, Record>> flags;  // stored as uint8 (1 = true)

    // Calls f(column) for every column, the lists in the order above.
    template <class F>
    void for_each(F&& f) const {
        for (const auto& c : i32) f(c);
        for (const auto& c : u64) f(c);
        for (const auto& c : i64) f(c);
        for (const auto& c : f64) f(c);
        for (const auto& c : flags) f(c);
    }
};

// The scalar fields of RealizationRecord (the curves and breaks are variable-length and kept
// apart), and those of BreakRecord.
const FieldColumns<RealizationRecord>& realization_columns();
const FieldColumns<BreakRecord>& break_columns();
const FieldColumns<FieldDrawRecord>& field_draw_columns();

struct SweepPointSummary {
    int sweep_point = 0;
    std::string label;  // e.g. "field.cov=0.3, diameter=1.18mm"
    double diameter_m = 0;
    int realizations = 0;  // records the statistics were computed from
    double mean_crushing_strength_mpa = 0, sd_crushing_strength_mpa = 0;
    WeibullFit lsq, mle;  // characteristic strengths in MPa
    WeibullIntervals intervals;
    // Size effect of the sweep points that differ from this one only in diameter, when there
    // are at least two sizes (the same fit is repeated on each of them).
    std::optional<SizeEffectFit> size_effect;
    // The sweep keys of this point and their values, e.g. {"field.cov", 0.3}, so a plot can put
    // sigma_c against COV or SOF without parsing the label.
    std::vector<NamedValue> coordinates;
    // Numerical error estimates and other per-point numbers, e.g. {"kl.variance_error", 0.01}.
    std::vector<NamedValue> metrics;
};

// The columns of /summary/sweep_points: the summary's scalar fields, then the size-effect fit.
template <class T>
using SummaryColumn = FieldColumn<T, SweepPointSummary>;

const std::vector<SummaryColumn<int>>& summary_int_columns();
const std::vector<SummaryColumn<double>>& summary_double_columns();
// Size-effect columns: the fit may be absent (size_effect_sizes = 0, the rest NaN).
struct SizeEffectColumn {
    const char* name;
    const char* unit;
    const char* description;
    double& (*field)(SizeEffectFit&);
};

const std::vector<SizeEffectColumn>& size_effect_columns();

}  // namespace rftdem::uq
