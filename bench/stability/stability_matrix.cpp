// The stability matrix: one crush of the calibrated model under stiff and extreme inputs, each
// with the outcome it must have (a real failure with finite, sane numbers and a time step set
// by the stiffest spring, or a clear error naming the cause), checked and printed as a table.
//
//   stability_matrix                 every case, then the table; exit 1 if any case failed
//   stability_matrix --case NAME     one case (what the CTest tests run)
//   stability_matrix --list          the case names
//
// Every case is the calibrated study (studies/calibrated.toml) at d = 1.0 mm with one
// realization on one thread, plus the case's keys. A reference with the same keys but one
// step gives the case's starting time step without running it (the crush records the
// smallest step it used, the first one when it stops after one step).
#include <fmt/format.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <exception>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "calibration/section.hpp"
#include "uq/store/results_store.hpp"
#include "uq/run/runner.hpp"
#include "uq/run/scene.hpp"
#include "uq/study/study.hpp"

using namespace rftdem;
namespace fs = std::filesystem;

// The case table names only the fields a case needs; the rest keep their defaults.
#pragma GCC diagnostic ignored "-Wmissing-field-initializers"

namespace {

// failure: a real failure (docs/model.md 5); no_failure: the crush ends at the displacement
// limit without one, and is stored as such (no strength); unstable: the run stops with an
// instability error naming it.
enum class Expect { failure, no_failure, unstable };

struct Case {
    std::string name;
    std::string keys;  // TOML added to the base study
    Expect expect = Expect::failure;
    double safety_override = 0;  // > 0: the runner's verification hook
    std::string why;             // the assertion, in words (printed in the table)
    // Extra checks on the outcome; return "" when they hold, else the reason.
    std::function<std::string(const struct Outcome&)> check;
    bool needs_homogeneous = false;  // the check compares with the cov_0 case's strength
    double diameter_mm = 1.0;
    // A change relative to the calibrated set (x100 a modulus, say), applied after parsing.
    std::function<void(uq::Study&)> scale;
};

struct Outcome {
    bool ran = false;
    std::string error;  // the exception text, if the run failed
    uq::RealizationRecord record;
    double first_time_step_s = 0;       // of the same case's inputs, one step
    double reference_time_step_s = 0;   // the base case's first step
    double reference_strength_mpa = 0;  // the homogeneous particle's strength (cov_0), when asked
    // The field's extremes over the particle's balls, this case's and the base's (1 where
    // there is no field).
    double field_min = 1, field_max = 1, reference_field_min = 1, reference_field_max = 1;
    double seconds = 0;
};

fs::path studies_dir;
fs::path scratch;

uq::Study make_study(const Case& c) {
    const std::string text = fmt::format(R"([study]
base = "calibrated.toml"
name = "stability-{0}"
output = "{1}/{0}.h5"
[specimen]
diameters_mm = [{3}]
[monte_carlo]
realizations = 1
threads = 1
bootstrap_resamples = 100
[output]
curves = false
{2}
)",
                                         c.name, scratch.string(), c.keys, c.diameter_mm);
    return uq::parse_study(text, studies_dir / ("stability-" + c.name + ".toml"));
}

// Runs a case's study; the record of its one realization, or the error.
Outcome run_case(const Case& c, double safety_override,
                 const std::function<void(uq::Study&)>& edit = {}) {
    Outcome out;
    const auto start = std::chrono::steady_clock::now();
    try {
        uq::Study study = make_study(c);
        if (c.scale) c.scale(study);
        if (edit) edit(study);
        fs::remove(study.output_path());
        uq::RunOptions options;
        options.time_step_safety_override = safety_override;
        const auto outcome = uq::run_study(study, options);
        const auto file = uq::ResultsStore::read(outcome.results_path);
        if (file.records.size() != 1) throw std::runtime_error("expected one record");
        out.record = file.records.front();
        out.ran = true;
        fs::remove(outcome.results_path);
    } catch (const std::exception& e) {
        out.error = e.what();
    }
    out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return out;
}

// One step of the case: its first time step and its field. Unless the bond modulus is random,
// the field does not touch the step: it is then left out, which skips its set-up.
uq::RealizationRecord first_step_record(const Case& c) {
    const Outcome o = run_case(c, 0, [](uq::Study& s) {
        s.loading.max_steps = 1;
        if (!uq::random_properties(s).modulus) s.field.cov = 0;
    });
    uq::RealizationRecord r = o.record;
    if (!o.ran) r.time_step_s = NAN;
    return r;
}

bool is_real_failure(const uq::RealizationRecord& r) {
    const int broken = r.bonds_broken_tension + r.bonds_broken_shear;
    return r.failed_by_drop && std::isfinite(r.crushing_strength_mpa) &&
           r.crushing_strength_mpa > 0 && broken >= 0.01 * r.bonds_total &&
           r.displacement_at_peak_m > 0;
}

std::string ratio_within(double value, double lo, double hi, const char* what) {
    if (value >= lo && value <= hi) return "";
    return fmt::format("{} = {:.4g}, outside [{:.4g}, {:.4g}]", what, value, lo, hi);
}

std::vector<Case> cases() {
    const Case base{"base", "", Expect::failure, 0, "a real failure at the calibrated set", {}};
    auto same_step = [](const Outcome& o) {
        // Nothing in these cases touches a stiffness: the first step is the base case's, to
        // the last bit (the same springs on the same balls).
        return o.first_time_step_s == o.reference_time_step_s
                   ? std::string()
                   : fmt::format("first time step {:.6g} s differs from the base's {:.6g} s",
                                 o.first_time_step_s, o.reference_time_step_s);
    };
    // A COV changed where the field drives the bond modulus (the default: all four
    // properties): each bond's modulus is Ē times its balls' mean coefficient, so a ball's
    // stiffness sum K lies between the smallest and the largest coefficient times its uniform
    // value, and dt ~ 1/sqrt(K): the ratio of two fields' steps lies within the square roots of
    // their extremes. With uniform moduli it is the base's step exactly.
    auto step_follows_the_moduli = [same_step](const Outcome& o) {
        if (o.reference_field_max == 1 && o.field_max == 1) return same_step(o);
        const double lo = std::sqrt(o.field_min / o.reference_field_max),
                     hi = std::sqrt(o.field_max / o.reference_field_min);
        return ratio_within(o.first_time_step_s / o.reference_time_step_s, 1 / hi, 1 / lo,
                            "dt / dt_base");
    };
    auto stiffer_by_100 = [](const Outcome& o) {
        // One family of springs x100: every ball's stiffness sum K grows by a factor in
        // [1, 100], so dt falls by a factor in [1, 10]. Bonds and contacts each carry a large
        // share of K here, so the step must fall by more than 3: the time step follows the
        // stiffest springs.
        return ratio_within(o.first_time_step_s / o.reference_time_step_s, 0.1, 1.0 / 3.0,
                            "dt / dt_base");
    };
    std::vector<Case> list{
        base,
        {"cov_0", "[field]\ncov = 0.0\n", Expect::failure, 0,
         "homogeneous: a real failure, dt / dt_base within the moduli's field",
         step_follows_the_moduli},
        {"cov_0.001", "[field]\ncov = 0.001\n", Expect::failure, 0,
         "sigma within 2 % of the homogeneous particle's (a field of 0.1 % moves strengths by ~0.1 "
         "%)",
         [](const Outcome& o) {
             return ratio_within(o.record.crushing_strength_mpa / o.reference_strength_mpa, 0.98,
                                 1.02, "sigma / sigma(cov 0)");
         },
         true},
        {"cov_1", "[field]\ncov = 1.0\n", Expect::failure, 0,
         "a real failure, dt / dt_base within the moduli's field", step_follows_the_moduli},
        {"cov_3", "[field]\ncov = 3.0\n", Expect::failure, 0,
         "weaker than the homogeneous particle: the median bond strength is 1/sqrt(10) of the mean",
         [](const Outcome& o) {
             return ratio_within(o.record.crushing_strength_mpa / o.reference_strength_mpa, 0.0,
                                 1.0, "sigma / sigma(cov 0)");
         },
         true},
        {"sof_5e-5",
         "[field]\nsof_m = 5e-5\n",
         Expect::failure,
         0,
         "SOF below the ball spacing: a real failure",
         {}},
        {"sof_5e-3",
         "[field]\nsof_m = 5e-3\n",
         Expect::failure,
         0,
         "SOF above the particle: a real failure",
         {}},
        {"sof_0.05", "[field]\nsof_m = 0.05\n", Expect::failure, 0, "SOF 50 d: a real failure", {}},
        {"bond_modulus_x0.01", "", Expect::no_failure, 0,
         "soft bonds carry 1/100 of the load at the same strain: no bond reaches its strength by "
         "30 % of d, "
         "so no failure and no strength; a longer step (K falls, by at most 100)",
         [](const Outcome& o) {
             return ratio_within(o.first_time_step_s / o.reference_time_step_s, 1.0, 10.0,
                                 "dt / dt_base");
         },
         false, 1.0, [](uq::Study& s) { s.bond.modulus_pa *= 0.01; }},
        {"bond_modulus_x100", "", Expect::failure, 0,
         "stiff bonds: a real failure, dt / dt_base in [0.1, 1/3]", stiffer_by_100, false, 1.0,
         [](uq::Study& s) { s.bond.modulus_pa *= 100; }},
        {"ball_modulus_x100", "", Expect::failure, 0,
         "stiff balls: a real failure, dt / dt_base in [0.1, 1/3]", stiffer_by_100, false, 1.0,
         [](uq::Study& s) { s.contact.modulus_pa *= 100; }},
        {"stiffness_ratio_0.1", "[contact]\nstiffness_ratio = 0.1\n[bond]\nstiffness_ratio = 0.1\n",
         Expect::failure, 0, "shear springs 10 x the normal: a real failure, a shorter step",
         [](const Outcome& o) {
             return ratio_within(o.first_time_step_s / o.reference_time_step_s, 0.1, 1.0,
                                 "dt / dt_base");
         }},
        {"stiffness_ratio_10",
         "[contact]\nstiffness_ratio = 10.0\n[bond]\nstiffness_ratio = 10.0\n", Expect::failure, 0,
         "shear springs 0.1 x the normal: a real failure, a longer step",
         [](const Outcome& o) {
             return ratio_within(o.first_time_step_s / o.reference_time_step_s, 1.0, 10.0,
                                 "dt / dt_base");
         }},
        {"velocity_x0.1", "", Expect::failure, 0, "slow plate: a real failure, the base's step",
         same_step, false, 1.0, [](uq::Study& s) { s.loading.plate_velocity_m_per_s *= 0.1; }},
        {"velocity_x10", "", Expect::failure, 0, "fast plate: a real failure, the base's step",
         same_step, false, 1.0, [](uq::Study& s) { s.loading.plate_velocity_m_per_s *= 10; }},
        {"friction_beyond_bound",
         "[bond]\nfriction_angle_deg = 70.0\n[field]\ncov = 1.0\nproperties = "
         "[\"tensile_strength\", \"cohesion\", "
         "\"friction_angle\"]\n",
         Expect::failure, 0, "friction angles above the 80 deg cap are bounded and counted",
         [](const Outcome& o) {
             return o.record.field.bounded_friction_bonds > 0
                        ? std::string()
                        : std::string("no bounded friction angle counted");
         }},
        {"d_0.3mm",
         "",
         Expect::failure,
         0,
         "a 0.3 mm particle (about 4 balls across): a real failure",
         {},
         false,
         0.3},
        {"d_1.8mm", "", Expect::failure, 0, "a 1.8 mm particle: a real failure", {}, false, 1.8},
        {"dt_above_limit",
         "",
         Expect::unstable,
         3.0,
         "a step 3 x the safe one (above the Verlet limit): stopped as unstable, no strength",
         {}},
    };
    return list;
}

struct Row {
    std::string name, outcome, verdict;
    double dt = NAN, steps = NAN, sigma = NAN, seconds = NAN;
    bool pass = false;
};

Row run(const Case& c, const std::vector<Case>& all) {
    Outcome o = run_case(c, c.safety_override);
    Row row;
    row.name = c.name;
    row.seconds = o.seconds;
    auto fail = [&](std::string why) {
        row.verdict = "FAIL: " + why;
        row.pass = false;
        return row;
    };
    if (c.expect == Expect::unstable) {
        row.outcome = o.ran ? "ran" : "error";
        if (o.ran) return fail("it ran to a result; an instability was expected");
        if (o.error.find("unstable at step") == std::string::npos)
            return fail("the error does not name the instability: " + o.error);
        row.outcome = o.error.substr(o.error.find("unstable at step"));
        if (row.outcome.size() > 60) row.outcome = row.outcome.substr(0, 57) + "...";
        row.verdict = "ok: " + c.why;
        row.pass = true;
        return row;
    }
    if (!o.ran) {
        row.outcome = "error";
        return fail(o.error);
    }
    const auto& r = o.record;
    row.dt = r.time_step_s;
    row.steps = static_cast<double>(r.steps);
    row.sigma = r.crushing_strength_mpa;
    const int broken = r.bonds_broken_tension + r.bonds_broken_shear;
    row.outcome = fmt::format("{}, {}/{} bonds broken", r.failed_by_drop ? "failure" : "no failure",
                              broken, r.bonds_total);
    if (c.expect == Expect::no_failure) {
        if (r.failed_by_drop) return fail("a failure where none was expected");
        if (r.steps >= make_study(c).loading.max_steps)
            return fail("stopped by the step limit, not the displacement limit");
    } else if (!is_real_failure(r)) {
        return fail("not a real failure (docs/model.md 5)");
    }
    // The crush kept to the stable side: the smallest step it used is at most its first one
    // (the step is refreshed as the contacts change, never raised above the safe estimate).
    const uq::RealizationRecord first = first_step_record(c), base = first_step_record(all.front());
    o.first_time_step_s = first.time_step_s;
    o.reference_time_step_s = base.time_step_s;
    o.field_min = first.field.min;
    o.field_max = first.field.max;
    o.reference_field_min = base.field.min;
    o.reference_field_max = base.field.max;
    if (!(r.time_step_s <= o.first_time_step_s * (1 + 1e-12)))
        return fail(fmt::format("smallest step {:.6g} s above the first {:.6g} s", r.time_step_s,
                                o.first_time_step_s));
    if (c.needs_homogeneous) {
        for (const auto& k : all)
            if (k.name == "cov_0") {
                const Outcome h = run_case(k, 0);
                if (!h.ran || !is_real_failure(h.record))
                    return fail("the homogeneous reference did not fail");
                o.reference_strength_mpa = h.record.crushing_strength_mpa;
            }
    }
    if (c.check) {
        const std::string why = c.check(o);
        if (!why.empty()) return fail(why);
    }
    row.verdict = "ok: " + c.why;
    row.pass = true;
    return row;
}

void print(const std::vector<Row>& rows) {
    std::printf("%-22s %-34s %11s %9s %10s %8s  %s\n", "case", "outcome", "dt (s)", "steps",
                "sigma MPa", "seconds", "verdict");
    for (const auto& r : rows)
        std::printf("%-22s %-34s %11.4g %9.0f %10.3f %8.1f  %s\n", r.name.c_str(),
                    r.outcome.c_str(), r.dt, r.steps, r.sigma, r.seconds, r.verdict.c_str());
}

}  // namespace

int main(int argc, char** argv) {
    rftdem::calibration::declare_section();  // the studies it loads hold [calibration]
    studies_dir = fs::path(RFTDEM_SOURCE_DIR) / "studies";
    scratch = fs::temp_directory_path() /
              fmt::format("rftdem-stability-{}", static_cast<long>(::getpid()));
    const auto all = cases();
    std::vector<Case> chosen;
    for (int i = 1; i < argc; ++i) {
        if (!std::strcmp(argv[i], "--list")) {
            for (const auto& c : all) std::printf("%s\n", c.name.c_str());
            return 0;
        }
        if (!std::strcmp(argv[i], "--case") && i + 1 < argc) {
            const std::string name = argv[++i];
            bool found = false;
            for (const auto& c : all)
                if (c.name == name) chosen.push_back(c), found = true;
            if (!found) {
                std::fprintf(stderr, "stability_matrix: no case '%s' (--list names them)\n",
                             name.c_str());
                return 2;
            }
            continue;
        }
        std::fprintf(stderr, "usage: stability_matrix [--list | --case NAME ...]\n");
        return 2;
    }
    if (chosen.empty()) chosen = all;
    fs::create_directories(scratch);
    std::vector<Row> rows;
    bool ok = true;
    for (const auto& c : chosen) {
        rows.push_back(run(c, all));
        ok = ok && rows.back().pass;
    }
    std::error_code ignored;
    fs::remove_all(scratch, ignored);
    print(rows);
    return ok ? 0 : 1;
}
