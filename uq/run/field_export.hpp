// `rftdem field`: random fields on the mother cube's ball centres, without DEM.
// Writes the fields to HDF5 (through Hdf5Writer) and VTK.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "uq/run/console.hpp"
#include "uq/study/study.hpp"

namespace rftdem::uq {

struct FieldSizeRow {
    std::string grid_label;
    double diameter_mm = 0;
    std::size_t balls = 0;
    std::string method;
    int modes = 0;
    int neighbours = 0;  // vecchia
    double jitter = 0;
    double mean_variance_error = 0, max_pointwise_variance_error = 0;
    double setup_seconds = 0, seconds_per_draw = 0;
    // Statistics of the ball coefficient over all draws of this size.
    double mean = 1, cov = 0, min = 1, max = 1, weak_fraction = 0;
    double weak_count_per_draw = 0;
};

// The field file (HDF5, schema_version 2). Datasets carry "unit" and "description" attributes;
// attribute names end in their unit (_m, _mm, _seconds, _bytes) or are dimensionless.
//
//   /                    attributes schema_version (int64) = 2, kind = "rftdem field draws",
//                        rftdem_version, study_text (the study in full), draws (int64)
//   /cube/               x_m, y_m, z_m, radius_m: float64 [n], the mother cube's balls
//   /particles/d<k>/     attribute diameter_mm; mother_index int32 [balls]: index into /cube
//                        of each ball of the k-th size's particle
//   /grid_points/p<i>/   one sweep point with a field (COV > 0); attributes label, method
//                        (cholesky, kl, kl_tensor, vecchia), kernel, cov, sof_{x,y,z}_m, modes,
//                        neighbours, jitter, captured_variance, mean_variance_error,
//                        max_pointwise_variance_error, max_correlation_error,
//                        setup_seconds, draw_seconds, memory_bytes, sampler (all of it as
//                        one line of text)
//     coefficient        float64 [draws, n] (or [n] for one draw): the lognormal coefficient
//                        at each /cube ball, draw r from the stream (study.seed, r)
//
// In h5py: c = f["grid_points/p0/coefficient"][:]; c[f["particles/d0/mother_index"][:]] is
// the 1st size's particle.
struct FieldRunOptions {
    std::string version = "unknown";  // stored in the file
    int draws = 1;                    // realizations per grid point
    std::filesystem::path output;     // HDF5 file; empty: <study stem>-field.h5
    bool vtk = true;                  // realization 0 of every grid point, whole cube
    Console* console = nullptr;
};

// Draws the fields of every grid point of the study; returns one row per (grid point, size).
std::vector<FieldSizeRow> run_field_study(const Study& study, const FieldRunOptions& options);
std::string field_table(const std::vector<FieldSizeRow>& rows);

}  // namespace rftdem::uq
