#pragma once
// Internal: uniform cell grid over a point set for radius and nearest-neighbour queries.
#include "field/points.hpp"

#include <cmath>
#include <cstddef>
#include <vector>

namespace rftdem::field::detail {

class CellGrid {
  public:
    // cell_m: edge of a cubic cell; the grid covers the bounding box.
    CellGrid(const PointSet& points, double cell_m);
    // Call fn(j, squared_distance) for every point within radius_m of (x, y, z).
    template <class Fn>
    void for_each_within(double x, double y, double z, double radius_m, Fn&& fn) const {
        const double r2 = radius_m * radius_m;
        int lo[3], hi[3];
        const double p[3] = {x, y, z};
        for (int a = 0; a < 3; ++a) {
            lo[a] = clamp_cell(a, std::floor((p[a] - radius_m - origin_[a]) / cell_));
            hi[a] = clamp_cell(a, std::floor((p[a] + radius_m - origin_[a]) / cell_));
        }
        for (int i = lo[0]; i <= hi[0]; ++i)
            for (int j = lo[1]; j <= hi[1]; ++j)
                for (int k = lo[2]; k <= hi[2]; ++k) {
                    const std::size_t c =
                        (static_cast<std::size_t>(i) * dims_[1] + j) * dims_[2] + k;
                    for (std::size_t s = start_[c]; s < start_[c + 1]; ++s) {
                        const std::size_t q = order_[s];
                        const double dx = points_->x[q] - x, dy = points_->y[q] - y,
                                     dz = points_->z[q] - z;
                        const double d2 = dx * dx + dy * dy + dz * dz;
                        if (d2 <= r2) fn(q, d2);
                    }
                }
    }

  private:
    int clamp_cell(int axis, double c) const {
        if (c < 0) return 0;
        if (c > dims_[axis] - 1) return dims_[axis] - 1;
        return static_cast<int>(c);
    }
    const PointSet* points_;
    double cell_;
    double origin_[3];
    int dims_[3];
    std::vector<std::size_t> start_, order_;
};

}  // namespace rftdem::field::detail
