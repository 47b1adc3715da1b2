#pragma once
// A simple cubic lattice of touching balls as a stand-in mother packing for tests
// that need a bonded particle but not a physical packing (fast, exact geometry).
#include "dem/packing.hpp"

namespace rftdem::dem::testing {

inline Packing cubic_lattice(int per_side, double radius_m) {
    Packing p;
    const double spacing = 2 * radius_m;
    p.cell_side_m = per_side * spacing;
    p.params.side_m = p.cell_side_m;
    for (int k = 0; k < per_side; ++k)
        for (int j = 0; j < per_side; ++j)
            for (int i = 0; i < per_side; ++i) {
                p.x.push_back((i + 0.5) * spacing);
                p.y.push_back((j + 0.5) * spacing);
                p.z.push_back((k + 0.5) * spacing);
                p.radius.push_back(radius_m);
            }
    p.params.ball_count = static_cast<int>(p.x.size());
    return p;
}

}  // namespace rftdem::dem::testing
