#pragma once
// The material of a crush (defaults: docs/model.md 6, dem/defaults.hpp). Per-bond properties arrive
// as arrays (one entry per bond of the specimen), so a random field is just other numbers.
#include <cstddef>
#include <numbers>
#include <vector>

#include "dem/bond_law.hpp"
#include "dem/defaults.hpp"

namespace rftdem::dem {

struct Material {
    double ball_modulus_pa = defaults::ball_modulus_pa;
    double ball_stiffness_ratio = defaults::ball_stiffness_ratio;
    double friction_coefficient = defaults::friction_coefficient;
    double density_kg_m3 = defaults::density_kg_m3;
    double local_damping = defaults::local_damping;
    // Each ball's moment of inertia is this times the solid sphere's 2/5 m R^2 (docs/model.md
    // 3). With the rotational springs of the bonds, sqrt(I/K_r) is below sqrt(m/K) and sets
    // the time step; a larger I lengthens it. The statics do not depend on I, the dynamics
    // do: a cost knob whose bias is measured (at 1.5, sigma within about 2 % of its value at 1;
    // docs/accuracy.md).
    double rotational_inertia_scale = defaults::rotational_inertia_scale;
    double bond_stiffness_ratio = defaults::bond_stiffness_ratio;
    double bond_radius_multiplier = defaults::bond_radius_multiplier;
    double moment_contribution_factor = defaults::moment_contribution;
    int bond_law = 0;               // index in bond_laws() (dem/bond_law.hpp): 0 the parallel bond
    LawSettings bond_law_settings;  // the law's own settings (its declared defaults if empty)
};

struct BondProperties {
    std::vector<double> modulus_pa, tensile_strength_pa, cohesion_pa, friction_angle_rad;

    static BondProperties uniform(std::size_t bond_count,
                                  double modulus_pa = defaults::bond_modulus_pa,
                                  double tensile_strength_pa = defaults::bond_tensile_strength_pa,
                                  double cohesion_pa = defaults::bond_cohesion_pa,
                                  double friction_angle_rad = defaults::bond_friction_angle_rad) {
        BondProperties p;
        p.modulus_pa.assign(bond_count, modulus_pa);
        p.tensile_strength_pa.assign(bond_count, tensile_strength_pa);
        p.cohesion_pa.assign(bond_count, cohesion_pa);
        p.friction_angle_rad.assign(bond_count, friction_angle_rad);
        return p;
    }
    std::size_t size() const { return modulus_pa.size(); }
};

}  // namespace rftdem::dem
