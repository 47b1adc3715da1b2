#include "field/cell_grid.hpp"

#include <algorithm>
#include <stdexcept>

namespace rftdem::field::detail {

CellGrid::CellGrid(const PointSet& points, double cell_m) : points_(&points) {
    const BoundingBox box = bounding_box(points);
    // At most ~ 2 million cells whatever the requested size.
    double longest = std::max({box.extent(0), box.extent(1), box.extent(2), 1e-300});
    cell_ = std::max(cell_m, longest / 128.0);
    for (int a = 0; a < 3; ++a) {
        origin_[a] = box.lo[a];
        dims_[a] = std::max(1, static_cast<int>(std::floor(box.extent(a) / cell_)) + 1);
    }
    const std::size_t cells = static_cast<std::size_t>(dims_[0]) * dims_[1] * dims_[2];
    std::vector<std::size_t> cell_of(points.size());
    start_.assign(cells + 1, 0);
    const std::vector<double>* c[3] = {&points.x, &points.y, &points.z};
    for (std::size_t q = 0; q < points.size(); ++q) {
        int idx[3];
        for (int a = 0; a < 3; ++a)
            idx[a] = clamp_cell(a, std::floor(((*c[a])[q] - origin_[a]) / cell_));
        cell_of[q] = (static_cast<std::size_t>(idx[0]) * dims_[1] + idx[1]) * dims_[2] + idx[2];
        ++start_[cell_of[q] + 1];
    }
    for (std::size_t k = 0; k < cells; ++k) start_[k + 1] += start_[k];
    order_.resize(points.size());
    std::vector<std::size_t> fill(start_.begin(), start_.end() - 1);
    for (std::size_t q = 0; q < points.size(); ++q) order_[fill[cell_of[q]]++] = q;
}

}  // namespace rftdem::field::detail
