#pragma once
// docs/model.md 6: the calibrated parameter set. Per-bond properties arrive as arrays
// (one entry per bond of the specimen), so a random field is just other numbers.
#include <cstddef>
#include <numbers>
#include <vector>

namespace rftdem::dem {

struct Material {
  double ball_modulus_pa = 2e9;
  double ball_stiffness_ratio = 1;
  double friction_coefficient = 0.577;
  double density_kg_m3 = 2650;
  double local_damping = 0.5;
  double bond_stiffness_ratio = 1;
  double bond_radius_multiplier = 1;
  double moment_contribution_factor = 1;
};

struct BondProperties {
  std::vector<double> modulus_pa, tensile_strength_pa, cohesion_pa, friction_angle_rad;

  static BondProperties uniform(std::size_t bond_count, double modulus_pa = 7e8, double tensile_strength_pa = 4.5e7,
                                double cohesion_pa = 4.5e7, double friction_angle_rad = std::numbers::pi / 6.0) {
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
