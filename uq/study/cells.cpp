// The cells of a study (cells.hpp).
#include "uq/study/cells.hpp"

#include <fmt/format.h>

namespace rftdem::uq {

std::vector<Cell> study_cells(const Study& study) {
    std::vector<Cell> cells;
    const auto points = sweep_points(study);
    const auto& sizes = study.specimen.diameters_mm;
    for (const auto& p : points) {
        for (std::size_t k = 0; k < sizes.size(); ++k) {
            Cell c;
            c.grid_point = p.index;
            c.size_index = static_cast<int>(k);
            c.index = p.index * static_cast<int>(sizes.size()) + static_cast<int>(k);
            c.diameter_m = sizes[k] * 1e-3;
            c.label = (p.assignments.empty() ? std::string() : p.label() + ", ") +
                      fmt::format("d={}mm", sizes[k]);
            cells.push_back(c);
        }
    }
    return cells;
}

}  // namespace rftdem::uq
