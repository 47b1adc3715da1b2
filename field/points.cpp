#include "field/points.hpp"

#include "field/random.hpp"

#include <algorithm>
#include <stdexcept>

namespace rftdem::field {

BoundingBox bounding_box(const PointSet& points) {
    if (points.size() == 0) throw std::invalid_argument("bounding_box: empty point set");
    BoundingBox box;
    const std::vector<double>* coords[3] = {&points.x, &points.y, &points.z};
    for (int a = 0; a < 3; ++a) {
        auto [lo, hi] = std::minmax_element(coords[a]->begin(), coords[a]->end());
        box.lo[a] = *lo;
        box.hi[a] = *hi;
    }
    return box;
}

PointSet uniform_cube_points(std::size_t n, double side_m, std::uint64_t seed) {
    RandomStream stream(seed, 0x706f696e7473ull);  // "points"
    PointSet points;
    points.x.reserve(n);
    points.y.reserve(n);
    points.z.reserve(n);
    for (std::size_t i = 0; i < n; ++i) {
        const double px = side_m * stream.uniform();
        const double py = side_m * stream.uniform();
        const double pz = side_m * stream.uniform();
        points.push_back(px, py, pz);
    }
    return points;
}

PointSet subset(const PointSet& points, const std::vector<std::size_t>& indices) {
    PointSet out;
    for (std::size_t i : indices) {
        if (i >= points.size()) throw std::out_of_range("subset: index beyond the point set");
        out.push_back(points.x[i], points.y[i], points.z[i]);
    }
    return out;
}

}  // namespace rftdem::field
