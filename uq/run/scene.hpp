// The one place where a study's numbers become dem/ and field/ inputs, and where a
// random field becomes per-bond properties (docs/model.md 4).
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <span>
#include <vector>

#include "dem/crush.hpp"
#include "dem/material.hpp"
#include "dem/packing.hpp"
#include "dem/specimen.hpp"
#include "field/kernel.hpp"
#include "field/sampler.hpp"
#include "uq/store/record.hpp"
#include "uq/study/study.hpp"

namespace rftdem::uq {

dem::PackingParams packing_params(const Study&);
dem::Material material(const Study&);
// The crushing test of a particle of diameter d (the plate speed scaled by d under
// loading.constant_strain_rate); with a non-empty vtk_directory, the ParaView moments the study
// asks for are written there.
dem::CrushSettings crush_settings(const Study&, double diameter_m,
                                  const std::filesystem::path& vtk_directory = {});
field::KernelSpec kernel_spec(const Study&);
field::SamplerSettings sampler_settings(const Study&);
std::filesystem::path cache_dir(const Study&);

// Per-bond properties of one realization of a specimen. `sampler` draws on the mother
// cube's ball centres (null when has_field is false); `seed` and `realization` select
// the random stream. Fills `summary` with the statistics of the specimen's ball
// coefficients (docs/model.md 7.5) and the count of bounded friction angles. `ball_coefficient`
// (optional) receives the per-ball coefficient of the specimen (for VTK), `bond_coefficient`
// (optional) the per-bond one (of the first property's field when they are independent).
dem::BondProperties realization_properties(const Study&, const dem::Specimen&,
                                           const field::GaussianSampler* sampler,
                                           std::uint64_t seed, std::uint64_t realization,
                                           FieldSummary& summary,
                                           std::vector<double>* ball_coefficient = nullptr,
                                           std::vector<double>* bond_coefficient = nullptr);

// The lognormal coefficient on the mother cube's ball centres of one field stream of one
// realization (stream k: property k of modulus, tensile_strength, cohesion, friction_angle when
// the fields are independent, 0 for the shared one). `normal` is scratch.
void cube_coefficients(const Study&, const field::GaussianSampler&, std::uint64_t seed,
                       std::uint64_t realization, std::uint64_t stream, std::vector<double>& normal,
                       std::vector<double>& cube);
// The stream whose field the FieldSummary of realization_properties describes (and the control
// variate's statistics use): the shared field's, or the first random property's.
std::uint64_t summary_stream(const Study&);

// Mother-cube ball centres as a field point set.
field::PointSet cube_points(const dem::Packing&);

}  // namespace rftdem::uq
