#pragma once
// The cells of a study: each (sweep grid point, particle size), in the order the results file's
// sweep_point numbers them.
#include <string>
#include <vector>

#include "uq/study/study.hpp"

namespace rftdem::uq {

// One (sweep point, size) cell of the study.
struct Cell {
    int index = 0;  // store's sweep_point: grid_point * sizes + size
    int grid_point = 0;
    int size_index = 0;
    double diameter_m = 0;
    std::string label;  // "field.cov=0.3, d=1.18mm"
};

// The cells of a study: grid points x sizes, in the store's sweep_point order.
std::vector<Cell> study_cells(const Study& study);

}  // namespace rftdem::uq
