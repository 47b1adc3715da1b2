#include "uq/run/scene.hpp"

#include <cmath>
#include <cstdlib>
#include <numbers>
#include <stdexcept>

#include "dem/bond_law.hpp"
#include "field/lognormal.hpp"

namespace rftdem::uq {
namespace {
constexpr double kMm = 1e-3;
constexpr double kDeg = std::numbers::pi / 180.0;
}  // namespace

dem::PackingParams packing_params(const Study& s) {
    dem::PackingParams p;
    p.side_m = s.specimen.side_mm * kMm;
    p.ball_count = static_cast<int>(s.specimen.ball_count);
    p.radius_min_m = s.specimen.radius_min_mm * kMm;
    p.radius_max_m = s.specimen.radius_max_mm * kMm;
    p.seed = s.specimen.packing_seed;
    return p;
}

dem::Material material(const Study& s) {
    dem::Material m;
    m.ball_modulus_pa = s.contact.modulus_pa;
    m.ball_stiffness_ratio = s.contact.stiffness_ratio;
    m.friction_coefficient = s.contact.friction_coefficient;
    m.density_kg_m3 = s.contact.density_kg_m3;
    m.local_damping = s.motion.local_damping;
    m.rotational_inertia_scale = s.motion.rotational_inertia_scale;
    m.bond_stiffness_ratio = s.bond.stiffness_ratio;
    m.bond_radius_multiplier = s.bond.radius_multiplier;
    m.moment_contribution_factor = s.bond.moment_contribution;
    m.bond_law = dem::bond_law_index(s.bond.law);
    m.bond_law_settings = s.bond.law_settings;
    return m;
}

dem::CrushSettings crush_settings(const Study& s, double diameter_m,
                                  const std::filesystem::path& vtk_directory) {
    dem::CrushSettings c;
    c.plate_velocity_m_per_s = s.loading.plate_velocity_m_per_s;
    c.elastic_speedup = s.loading.elastic_speedup;
    if (s.loading.constant_strain_rate)
        c.plate_velocity_m_per_s *= diameter_m / (s.loading.reference_diameter_mm * 1e-3);
    if (!vtk_directory.empty()) {
        c.vtk_directory = vtk_directory.string();
        c.vtk_displacement_ratios = s.output.vtk_ratios;
        c.vtk_interval_ratio = s.output.vtk_interval;
        c.vtk_at_peak = s.output.vtk_peak;
        c.vtk_at_stop = s.output.vtk_end;
    }
    c.failure_drop_fraction = s.loading.failure_drop_fraction;
    c.max_displacement_ratio = s.loading.max_displacement_ratio;
    c.time_step_safety = s.motion.time_step_safety;
    c.curve_samples = static_cast<int>(s.loading.curve_samples);
    c.max_steps = s.loading.max_steps;
    return c;
}

field::KernelSpec kernel_spec(const Study& s) {
    field::KernelSpec k;
    k.name = s.field.kernel;
    k.sof_m = s.field.sof_m;
    return k;
}

field::SamplerSettings sampler_settings(const Study& s) {
    field::SamplerSettings f;
    f.method = s.field.method;
    f.variance_error = s.field.variance_error;
    f.pointwise_variance_error = s.field.pointwise_variance_error;
    return f;
}

std::filesystem::path cache_dir(const Study& s) {
    if (!s.specimen.cache_dir.empty()) {
        std::filesystem::path p = s.specimen.cache_dir;
        return p.is_relative() ? s.source.parent_path() / p : p;
    }
    if (const char* xdg = std::getenv("XDG_CACHE_HOME"); xdg && *xdg)
        return std::filesystem::path(xdg) / "rftdem";
    if (const char* home = std::getenv("HOME"); home && *home)
        return std::filesystem::path(home) / ".cache" / "rftdem";
    return std::filesystem::temp_directory_path() / "rftdem-cache";
}

field::PointSet cube_points(const dem::Packing& packing) {
    field::PointSet p;
    p.x = packing.x;
    p.y = packing.y;
    p.z = packing.z;
    return p;
}

std::uint64_t summary_stream(const Study& s) {
    if (!s.field.independent) return 0;
    const RandomProperties w = random_properties(s);
    const bool which[] = {w.modulus, w.tensile_strength, w.cohesion, w.friction_angle};
    for (std::uint64_t k = 0; k < 4; ++k)
        if (which[k]) return k;
    return 0;
}

void cube_coefficients(const Study& s, const field::GaussianSampler& sampler, std::uint64_t seed,
                       std::uint64_t realization, std::uint64_t stream, std::vector<double>& normal,
                       std::vector<double>& cube) {
    normal.resize(sampler.report().n);
    cube.resize(sampler.report().n);
    sampler.draw(seed, realization, stream, normal);
    field::to_coefficient(s.field.cov, normal, cube);
}

dem::BondProperties realization_properties(const Study& s, const dem::Specimen& specimen,
                                           const field::GaussianSampler* sampler,
                                           std::uint64_t seed, std::uint64_t realization,
                                           FieldSummary& summary,
                                           std::vector<double>* ball_coefficient,
                                           std::vector<double>* bond_coefficient) {
    const std::size_t bonds = specimen.bond_count();
    dem::BondProperties props =
        dem::BondProperties::uniform(bonds, s.bond.modulus_pa, s.bond.tensile_strength_pa,
                                     s.bond.cohesion_pa, s.bond.friction_angle_deg * kDeg);
    summary = FieldSummary{};
    if (!has_field(s) || sampler == nullptr) {
        // docs/model.md 4: COV = 0 is the homogeneous run; every coefficient is exactly 1.
        summary.weak_fraction = 1.0;
        summary.weak_count = specimen.ball_count();
        if (ball_coefficient) ball_coefficient->assign(specimen.ball_count(), 1.0);
        if (bond_coefficient) bond_coefficient->assign(bonds, 1.0);
        return props;
    }

    const RandomProperties which = random_properties(s);
    const auto averaging = field::parse_bond_averaging(s.field.bond_averaging);
    const std::size_t cube_n = sampler->report().n;
    std::vector<double> normal(cube_n), ball_coef(specimen.ball_count()), bond_coef(bonds);
    std::vector<double> cube_coef(cube_n);

    // One shared field (property stream 0) or one per property (streams 0..3).
    auto draw_bond_coefficients = [&](std::uint64_t property, bool keep_summary) {
        cube_coefficients(s, *sampler, seed, realization, property, normal, cube_coef);
        for (std::size_t i = 0; i < ball_coef.size(); ++i)
            ball_coef[i] = cube_coef[static_cast<std::size_t>(specimen.mother_index[i])];
        field::bond_coefficients(ball_coef, specimen.bond_a, specimen.bond_b, averaging, bond_coef);
        if (keep_summary) {
            const auto st = field::field_statistics(ball_coef);
            summary.mean = st.mean;
            summary.cov = st.cov;
            summary.min = st.min;
            summary.max = st.max;
            summary.weak_fraction = st.weak_fraction;
            summary.weak_count = st.weak_count;
            if (ball_coefficient) *ball_coefficient = ball_coef;
            if (bond_coefficient) *bond_coefficient = bond_coef;
        }
    };
    auto scale = [&](std::vector<double>& values) {
        for (std::size_t b = 0; b < bonds; ++b) values[b] *= bond_coef[b];
    };

    const std::vector<std::pair<bool, std::vector<double>*>> order{
        {which.modulus, &props.modulus_pa},
        {which.tensile_strength, &props.tensile_strength_pa},
        {which.cohesion, &props.cohesion_pa},
        {which.friction_angle, &props.friction_angle_rad}};
    bool drawn = false;
    for (std::size_t k = 0; k < order.size(); ++k) {
        if (!order[k].first) continue;
        if (s.field.independent) {
            draw_bond_coefficients(k, !drawn);
        } else if (!drawn) {
            draw_bond_coefficients(0, true);
        }
        drawn = true;
        scale(*order[k].second);
    }
    if (which.friction_angle)
        summary.bounded_friction_bonds = static_cast<std::uint64_t>(field::bound_friction_angles(
            props.friction_angle_rad, s.field.friction_angle_max_deg * kDeg));
    return props;
}

}  // namespace rftdem::uq
