#pragma once
// docs/model.md 5: the single-particle crushing test between two rigid plates.
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "dem/defaults.hpp"
#include "dem/instability.hpp"
#include "dem/material.hpp"
#include "dem/specimen.hpp"

namespace rftdem::dem {

struct CrushSettings {
    // Quasi-static default, measured on the homogeneous 1.18 mm particle (default
    // packing, docs/model.md 6), sigma as the mean of three runs at time-step factors
    // 0.75/0.8/0.85 (single runs scatter by 2-5 % from round-off-level bifurcations):
    // 0.2 m/s 15.00 +- 0.22 MPa, 0.1 m/s 15.05 +- 0.41 (0.3 %); the pre-peak loading
    // branch agrees to 0.7 %; 0.4 m/s is ~7 % above 0.2. tests/dem/test_quasi_static.cpp.
    double plate_velocity_m_per_s = defaults::plate_velocity_m_per_s;
    // The plate moves this many times faster until the first bond breaks, then at
    // plate_velocity_m_per_s: the elastic phase before it is a fifth to a third of a crush's
    // steps (docs/accuracy.md). 1: one speed throughout (bit for bit the plain crush).
    double elastic_speedup = 1;
    double failure_drop_fraction =
        defaults::failure_drop_fraction;  // failure: force below this fraction of its running
                                          // maximum
    // The drop criterion is armed once the plate has moved this fraction of d, so the
    // first touch of single balls (forces of a few mN) cannot count as failure.
    double failure_arm_displacement_ratio = 0.002;
    // A drop is a failure only if the particle broke behind it: at least this fraction of
    // the bonds broken since the start. Real crushes of the 1.18 mm particle have broken
    // 10-17 % by the drop; start-up transients of stiff plate contacts drop with none or a
    // handful (0.1 %). A drop without breaks is not a failure and the loading goes on.
    double failure_min_broken_fraction = 0.01;
    double max_displacement_ratio =
        defaults::max_displacement_ratio;  // stop at this plate displacement / d
    double time_step_safety =
        defaults::time_step_safety;               // dt = safety * min sqrt(m/K) (docs/model.md 3)
    double fixed_time_step_s = 0;                 // > 0 overrides the stiffness-based time step
    int curve_samples = defaults::curve_samples;  // the recorded curve has at most this many points
    std::int64_t max_steps = defaults::max_steps;
    // Optional ParaView output (dem/vtk.hpp: .vtp files and a .pvd series) into vtk_directory:
    // at each listed plate displacement / d, every vtk_interval_ratio of d (0: none), at the
    // peak and at the end (tagged "failure" after a force drop, else "stop") if asked.
    std::string vtk_directory;
    std::vector<double> vtk_displacement_ratios;
    double vtk_interval_ratio = 0;
    bool vtk_at_peak = false;
    bool vtk_at_stop = false;
    // The state at the running maximum is copied at most every this many steps, so the peak
    // moment lies within that many steps of the peak (1: exactly at it, at a copy per rise).
    std::int64_t vtk_peak_stride = 8;
    bool profile = false;  // time the phases of the step (CrushResult::profile_*)
    // Whether the bond kernel prefetches its next block (dem/bond_law.hpp): automatic by
    // default, the kernel timing itself both ways; the results are the same every way.
    BondPrefetch bond_prefetch = BondPrefetch::automatic;
    // Whether the bond forces are summed in padded sums where the build has them (AVX2, AVX-512;
    // Scene::set_padded_sums): the results are the same either way.
    bool padded_sums = true;
    // Optional: called every progress_stride steps with the plate travel / d, the plate force
    // and its running maximum (N), for progress displays. Must be cheap; it runs on the
    // crushing thread.
    std::function<void(double displacement_ratio, double force_n, double max_force_n)> progress;
    std::int64_t progress_stride = 4096;
};

struct BondBreak {
    std::int64_t step;
    double time_s;
    double plate_displacement_m;  // the top plate's travel when it broke
    double x, y, z;  // the bond's contact point, m, particle frame (centre at the origin)
    bool tension;
    int bond;  // index into Specimen::bond_a / bond_b
};

struct CrushResult {
    double peak_force_n = 0;
    double crushing_strength_mpa = 0;  // F_p [N] / d [mm]^2
    double displacement_at_peak_m = 0;
    int bonds_total = 0, bonds_broken_tension = 0, bonds_broken_shear = 0;
    std::int64_t steps = 0;
    double time_step_s = 0;  // the smallest time step used
    double wall_seconds = 0;
    bool failed_by_drop = false;   // a real failure (docs/model.md 5); nothing else has a strength
    std::string stop_reason;       // "force drop", "displacement limit", "step limit"
    int drops_without_breaks = 0;  // force drops that did not count: too few bonds broken
    std::vector<double> curve_displacement_m, curve_force_n;
    std::vector<BondBreak> breaks;
    int ball_count = 0;
    // Phase times (s) when CrushSettings::profile is set.
    double profile_bonds_s = 0, profile_contacts_s = 0, profile_walls_s = 0, profile_search_s = 0,
           profile_integration_s = 0;
    std::int64_t neighbour_rebuilds = 0;  // how often the contact candidates were searched
};

// Throws InstabilityError if the run goes unstable, std::invalid_argument on bad input
// (property arrays of the wrong length, values out of range).
CrushResult crush(const Specimen&, const Material&, const BondProperties&,
                  const CrushSettings& = {});

}  // namespace rftdem::dem
