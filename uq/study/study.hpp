// Study files: the TOML description of an RFT-DEM study (docs/model.md sections 1-7).
//
// One schema (study_schema()) drives parsing, validation, the README's key table
// (`rftdem schema`) and writing a study back out in full (to_toml()), so the three never
// disagree. Defaults are docs/model.md section 6, so a study file names only what differs.
#pragma once

#include <array>
#include <cstdint>
#include <any>
#include <filesystem>
#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <variant>
#include <vector>

#include "dem/bond_law.hpp"
#include "dem/defaults.hpp"
#include "field/defaults.hpp"

namespace rftdem::uq {

// Thrown for bad input found at run time rather than in the study file: an output path
// that is a folder or a device, a results file of another study or held by another run.
// The command exits with code 2 for it, as for a bad study file.
class InputError : public std::runtime_error {
  public:
    using std::runtime_error::runtime_error;
};

// Thrown for every bad study file. what() is one line: "file:line: key 'a.b' = value: why".
class StudyError : public InputError {
  public:
    using InputError::InputError;
};

struct StudySection {
    std::string name;        // study.name: a label for tables and plots
    std::string output;      // results file, relative to the study file's folder
    std::uint64_t seed = 1;  // study seed: realization i uses the stream (seed, i)
    // A base study file (relative to this one) whose keys this file starts from and may
    // override. Resolved at load time: a loaded Study holds the merged keys and an empty base.
    std::string base;
    // Results files (relative to this one) whose crushes this study takes instead of running
    // them again, where a cell of theirs describes the same crush (the same parameters,
    // field, stream seed and size; uq/run/runner.hpp). Not inherited from a base.
    std::vector<std::string> reuse;
};

// docs/model.md 1: the mother cube and the particles carved from it.
struct SpecimenSection {
    double side_mm = dem::defaults::cube_side_mm;
    std::int64_t ball_count = dem::defaults::ball_count;
    double radius_min_mm = dem::defaults::radius_min_mm;
    double radius_max_mm = dem::defaults::radius_max_mm;
    std::uint64_t packing_seed = 1;
    double bond_gap_ratio = dem::defaults::bond_gap_ratio;  // bond if gap < ratio (R_A + R_B)
    std::vector<double> diameters_mm{1.18};
    std::string cache_dir;  // empty: $XDG_CACHE_HOME/rftdem or ~/.cache/rftdem
};

// docs/model.md 2 and 6: linear contact between balls and with the plates.
struct ContactSection {
    double modulus_pa = dem::defaults::ball_modulus_pa;
    double stiffness_ratio = dem::defaults::ball_stiffness_ratio;
    double friction_coefficient = dem::defaults::friction_coefficient;
    double density_kg_m3 = dem::defaults::density_kg_m3;
};

// docs/model.md 2 and 6: parallel bonds (mean values; the random field multiplies them).
struct BondSection {
    double modulus_pa = dem::defaults::bond_modulus_pa;
    double tensile_strength_pa = dem::defaults::bond_tensile_strength_pa;
    double cohesion_pa = dem::defaults::bond_cohesion_pa;
    double friction_angle_deg = dem::defaults::bond_friction_angle_deg;
    double stiffness_ratio = dem::defaults::bond_stiffness_ratio;
    double radius_multiplier = dem::defaults::bond_radius_multiplier;
    double moment_contribution = dem::defaults::moment_contribution;
    std::string law = dem::defaults::bond_law;  // dem/bond_laws.cpp
    // The laws' own settings (bond.<key>, declared by each law; a choice by its index), only
    // the keys the study sets: the rest take the law's declared defaults.
    dem::LawSettings law_settings;
};

// docs/model.md 3.
struct MotionSection {
    double local_damping = dem::defaults::local_damping;
    double time_step_safety = dem::defaults::time_step_safety;
    double rotational_inertia_scale = dem::defaults::rotational_inertia_scale;
};

// docs/model.md 5: the crushing test.
struct LoadingSection {
    double plate_velocity_m_per_s =
        dem::defaults::plate_velocity_m_per_s;  // quasi-static check: dem/README.md
    // The plate this many times faster until the first bond breaks (1: one speed).
    double elastic_speedup = 1;
    // true: every size is loaded at the same strain rate, the plate speed being
    // plate_velocity_m_per_s * d / reference_diameter_mm (the speed holds at that size).
    bool constant_strain_rate = false;
    double reference_diameter_mm = 1.18;
    // true: realization i loads the particle along its own uniformly random direction (a
    // random rotation of the particle about its centre, the same for every size of the
    // realization, so the sizes stay nested and paired): each realization then sees its own
    // arrangement of balls against the plates, as grains are crushed in every orientation.
    // false: every realization loads along the mother cube's z axis. The default is random: a
    // laboratory population is crushed in every orientation (docs/readings.md).
    bool random_orientation = true;
    double failure_drop_fraction =
        dem::defaults::failure_drop_fraction;  // failure when F < fraction * running max
    double max_displacement_ratio =
        dem::defaults::max_displacement_ratio;  // stop at this plate displacement / d
    std::int64_t max_steps = dem::defaults::max_steps;
    std::int64_t curve_samples = dem::defaults::curve_samples;
};

// docs/model.md 4: the random field.
struct FieldSection {
    double cov = field::defaults::cov;
    std::array<double, 3> sof_m{field::defaults::sof_m, field::defaults::sof_m,
                                field::defaults::sof_m};
    std::string kernel = field::defaults::kernel;
    std::string method = field::defaults::method;
    double variance_error = field::defaults::variance_error;
    double pointwise_variance_error = field::defaults::pointwise_variance_error;
    // The source study's model: one field on all four bond properties, so a weak bond is also
    // soft (docs/model.md 4, docs/readings.md). ["tensile_strength", "cohesion",
    // "friction_angle"] is the reading in which the stiffness does not follow the modulus.
    std::vector<std::string> properties{"modulus", "tensile_strength", "cohesion",
                                        "friction_angle"};
    bool independent = false;  // one field per property instead of one shared
    std::string bond_averaging = "arithmetic";
    double friction_angle_max_deg = 80.0;
};

struct MonteCarloSection {
    std::int64_t realizations = 30;  // per cell; with max_realizations, the first checkpoint
    // Sequential Monte Carlo: when max_realizations > 0, a cell grows through the checkpoints
    // N_0 = realizations, N_k+1 = min(max, ceil(1.5 N_k)) until the relative half-widths of its
    // sigma_c and m intervals are at most the targets (0: no target for that one).
    std::int64_t max_realizations = 0;
    double target_strength_half_width = 0;
    double target_modulus_half_width = 0;
    bool independent_streams = false;  // per sweep point, instead of paired comparisons
    std::int64_t threads = 0;          // 0: all cores
    std::int64_t bootstrap_resamples = 1000;
    double confidence = 0.95;
    // The estimator of sigma_c and m (docs/model.md 5.3). "plain": the Weibull fits of the
    // crushes alone. "control_variate": besides, the moments of ln(sigma) by regression on cheap
    // statistics of each particle's field over field_draws draws per cell; it falls back to the
    // plain moments where the statistics explain less than control_min_r2 of the scatter.
    std::string estimator = "plain";
    std::int64_t field_draws = 2000;
    std::vector<std::string> controls{"mean", "low_mean"};
    double control_min_r2 = 0.3;
    // Multi-fidelity Monte Carlo (docs/model.md 5, uq/report/multi_fidelity.hpp): keys set on
    // top of this study ("loading.plate_velocity_m_per_s=1.6") make the low fidelity, the same
    // fields crushed more cheaply; `rftdem run` crushes low_fidelity_ratio times as many
    // realizations of it into <output stem>.low.h5 after this study and prints the
    // multi-fidelity estimate. Empty: none.
    std::vector<std::string> low_fidelity;
    double low_fidelity_ratio = 4;
};

struct OutputSection {
    bool curves = true;
    bool breaks = true;  // the crack record: every bond break
    bool vtk = false;
    std::vector<double> vtk_realizations{0.0};  // which realizations of each cell are written
    // listed: the realizations above; all: every one; failures: every one that ends in a
    // failure (the series of the others are removed once their crush has ended).
    std::string vtk_select = "listed";
    std::string vtk_dir;  // empty: <output stem>-vtk beside the results
    // The moments of the ParaView series (realization 0 of each cell): these plate
    // displacements / d, one every vtk_interval of d (0: none), the peak, and the end.
    std::vector<double> vtk_ratios{0.0};
    double vtk_interval = 0;
    bool vtk_peak = true;
    bool vtk_end = true;
};

// One axis of the sweep grid. Several [[sweep]] tables form a full grid.
struct Sweep {
    std::string key;  // a numeric key path, e.g. "field.cov"
    std::vector<double> values;
};

struct Study {
    std::filesystem::path source;  // the file it was read from ("" if built in code)
    StudySection study;
    SpecimenSection specimen;
    ContactSection contact;
    BondSection bond;
    MotionSection motion;
    LoadingSection loading;
    FieldSection field;
    MonteCarloSection monte_carlo;
    OutputSection output;
    // Sections declared by the parts above uq/ (calibration/ declares [calibration]), by name
    // (uq/study/schema.hpp: declare_section).
    std::map<std::string, std::any> sections;
    std::vector<Sweep> sweeps;
    std::vector<std::filesystem::path> bases;  // base study files merged in, nearest first

    // The results file: study.output resolved against the study file's folder.
    std::filesystem::path output_path() const;
    // study.reuse, each resolved the same way.
    std::vector<std::filesystem::path> reuse_paths() const;
};

// One point of the sweep grid: the study with the sweep values applied.
struct SweepPoint {
    int index = 0;
    std::vector<std::pair<std::string, double>> assignments;  // (key, value) per sweep axis
    Study study;
    std::string label() const;  // "field.cov=0.3, field.sof_m=0.001" or "base"
};

// Reads, parses and validates a study file. Throws StudyError.
// `overrides` are "section.key=value" assignments (the command line's --set), applied to the
// file's own keys before validation, so they are checked exactly like the file; a value is
// TOML (0.5, [1.0, 1.2], "text"), and a bare word without quotes is taken as a string.
// Messages about an override name it ("--set field.cov=-1: key 'field.cov' = -1: ...").
Study load_study(const std::filesystem::path& path, const std::vector<std::string>& overrides = {});
// Same, from text (path is used for messages and relative paths only).
Study parse_study(const std::string& text, const std::filesystem::path& path,
                  const std::vector<std::string>& overrides = {});

// The study written back out in full, every default filled in, in schema order.
// Parsing it gives the same study; equal studies give identical text.
std::string to_toml(const Study& study);
// Only the keys whose values differ from their defaults (full key names, schema order), and
// the sweeps: a text that stays the same when rftdem adds a key at a default that changes
// nothing, as to_toml()'s does not. Equal studies give identical text; it names a study only
// for one rftdem's defaults.
std::string changed_keys_toml(const Study& study);

// The sweep grid (one point, "base", when there are no sweeps).
std::vector<SweepPoint> sweep_points(const Study& study);

// Sets one numeric key (as used by sweeps and calibration); validates the range.
// Throws StudyError naming the key and value.
void set_numeric(Study& study, const std::string& key, double value);
double get_numeric(const Study& study, const std::string& key);
// Whether a key is a real-valued (not integer) numeric key: what calibration may vary.
bool is_real_key(const std::string& key);
// The keys of a calibration variable: "a+b" ties a and b (b follows a's relative change).
std::vector<std::string> split_tied_keys(const std::string& variable);
// Expected relative 95 % half-width of the least-squares Weibull modulus from n strengths
// (measured on Weibull samples: standard deviation 0.93-1.0 / sqrt(n) for n = 10-120).
double lsq_modulus_half_width(double n);

// The schema as a Markdown table (key, type, unit, default, range, meaning).
std::string schema_markdown();
// Every key path the schema knows, for "did you mean" and for tests.
std::vector<std::string> schema_keys();

// Which bond properties vary (docs/model.md 4: E, sigma_c, c, phi), in that order.
struct RandomProperties {
    bool modulus = false, tensile_strength = false, cohesion = false, friction_angle = false;
};
RandomProperties random_properties(const Study&);

// The field is "off" when COV = 0 (docs/model.md 4: homogeneous, no field step).
inline bool has_field(const Study& s) { return s.field.cov > 0; }
// Whether realizations differ: a field, or a random loading direction. A cell that is not
// random is one deterministic crush.
inline bool is_random(const Study& s) { return has_field(s) || s.loading.random_orientation; }

}  // namespace rftdem::uq
