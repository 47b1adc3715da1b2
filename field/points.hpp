#pragma once
#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace rftdem::field {

// Points as structure of arrays, coordinates in metres.
struct PointSet {
    std::vector<double> x, y, z;
    std::size_t size() const { return x.size(); }
    void push_back(double px, double py, double pz) {
        x.push_back(px);
        y.push_back(py);
        z.push_back(pz);
    }
};

struct BoundingBox {
    std::array<double, 3> lo{0, 0, 0}, hi{0, 0, 0};
    double extent(int axis) const { return hi[axis] - lo[axis]; }
};

BoundingBox bounding_box(const PointSet& points);

// n points uniform in the cube [0, side_m]^3 (for tests and benchmarks; reproducible).
PointSet uniform_cube_points(std::size_t n, double side_m, std::uint64_t seed);

// The subset of `points` whose indices are listed.
PointSet subset(const PointSet& points, const std::vector<std::size_t>& indices);

}  // namespace rftdem::field
