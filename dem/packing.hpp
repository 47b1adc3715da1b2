#pragma once
// docs/model.md 1.1: the mother cube, a dense random packing built by radius expansion
// with frictionless relaxation, seeded, reproducible and cached on disk.
#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "dem/defaults.hpp"

namespace rftdem::dem {

struct PackingParams {
    double side_m = defaults::cube_side_mm * 1e-3;
    int ball_count = defaults::ball_count;
    double radius_min_m = defaults::radius_min_mm * 1e-3;
    double radius_max_m = defaults::radius_max_mm * 1e-3;
    std::uint64_t seed = 1;
};

struct Packing {
    std::vector<double> x, y, z, radius;  // centres in [0, cell_side_m)^3
    PackingParams params;
    double cell_side_m =
        0;  // side of the (periodic) cell the balls fill; the cube centre is cell_side_m/2
    double solid_fraction = 0, mean_overlap_ratio = 0, unbalanced_force_ratio = 0,
           coordination_number = 0, build_seconds = 0;
};

Packing build_packing(const PackingParams&,
                      const std::function<void(const std::string&)>& log = {});
// Cached under cache_dir as packing-<hash of all params>.bin; rebuilt if absent or unreadable.
Packing load_or_build_packing(const PackingParams&, const std::filesystem::path& cache_dir,
                              const std::function<void(const std::string&)>& log = {});

}  // namespace rftdem::dem
