#pragma once
// docs/model.md 6: the published study's parameter set, stated once. The engine's structs
// (Material, ContactSettings, BondSpec, BondProperties) and the study file's defaults
// (uq/study/study.hpp) all start from these numbers.
#include <numbers>

namespace rftdem::dem::defaults {

// docs/model.md 1: the mother cube of balls, in mm as the study file states them (the engine
// takes them x 1e-3, which gives exactly 2e-3, 3e-5 and 4e-5 m).
inline constexpr double cube_side_mm = 2.0;
inline constexpr int ball_count = 28844;
inline constexpr double radius_min_mm = 0.03;
inline constexpr double radius_max_mm = 0.04;
inline constexpr double ball_modulus_pa = 2e9;         // E
inline constexpr double ball_stiffness_ratio = 1;      // k_r
inline constexpr double friction_coefficient = 0.577;  // mu
inline constexpr double density_kg_m3 = 2650;
inline constexpr double local_damping = 0.5;               // docs/model.md 3: beta
inline constexpr double bond_modulus_pa = 7e8;             // E_bar
inline constexpr double bond_tensile_strength_pa = 4.5e7;  // sigma_c_bar
inline constexpr double bond_cohesion_pa = 4.5e7;          // c_bar
inline constexpr double bond_friction_angle_deg = 30;      // phi_bar
inline constexpr double bond_friction_angle_rad = bond_friction_angle_deg * std::numbers::pi / 180;
inline constexpr double bond_stiffness_ratio = 1;
inline constexpr double bond_radius_multiplier = 1;  // lambda_bar
inline constexpr double moment_contribution = 1;     // beta_bar
// The bond law (bond.law): the first of dem/bond_laws.cpp's table, which checks it.
inline constexpr const char* bond_law = "parallel_bond";
// docs/model.md 1: a pair is bonded when its gap is below this fraction of R_A + R_B. 0: the
// touching and overlapping pairs, as PFC's bond method does by default (its gap interval
// (-inf, 0]; docs/readings.md measures 0.02, 0.05 and 0.1 against it).
inline constexpr double bond_gap_ratio = 0;
// docs/model.md 3 and 5: the integration and the crushing test.
inline constexpr double time_step_safety = 0.8;          // dt = safety x the critical estimate
inline constexpr double rotational_inertia_scale = 1.0;  // I = scale x 2/5 m R^2 (docs/model.md 3)
inline constexpr double plate_velocity_m_per_s = 0.2;
inline constexpr double failure_drop_fraction = 0.5;   // failure: F below this x its maximum
inline constexpr double max_displacement_ratio = 0.3;  // stop at this plate travel / d
inline constexpr long long max_steps = 20'000'000;
inline constexpr int curve_samples = 200;

}  // namespace rftdem::dem::defaults
