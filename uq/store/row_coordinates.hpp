#pragma once
// Internal to uq/store/: the sweep coordinates of each realization row (its sweep point's key
// values and its diameter), so that a partial file maps onto the grid without rebuilding it.
// From the stored study text; none when it is not a study (the store's unit tests store other
// texts).
#include <limits>
#include <string>
#include <vector>

#include "uq/store/record.hpp"
#include "uq/study/study.hpp"

namespace rftdem::uq::store_detail {

struct RowCoordinates {
    std::vector<SweepPoint> points;
    std::size_t sizes = 0;
    std::vector<std::string> keys;  // the sweep's keys, in the points' order

    explicit RowCoordinates(const std::string& study_text) {
        try {
            const Study study = parse_study(study_text, "results.toml");
            points = sweep_points(study);
            sizes = study.specimen.diameters_mm.size();
        } catch (const std::exception&) {
            return;
        }
        if (points.empty() || sizes == 0) {
            points.clear();
            return;
        }
        for (const auto& [key, value] : points.front().assignments) keys.push_back(key);
    }
    bool any() const { return !points.empty(); }
    // Column `key` (or "diameter_mm") of the rows.
    std::vector<double> column(const std::string& key,
                               const std::vector<RealizationRecord>& rows) const {
        std::vector<double> values;
        values.reserve(rows.size());
        for (const auto& r : rows) {
            if (key == "diameter_mm") {
                values.push_back(r.diameter_m * 1e3);
                continue;
            }
            double v = std::numeric_limits<double>::quiet_NaN();
            const auto g = static_cast<std::size_t>(r.sweep_point) / sizes;
            if (g < points.size())
                for (const auto& [k, value] : points[g].assignments)
                    if (k == key) v = value;
            values.push_back(v);
        }
        return values;
    }
};

}  // namespace rftdem::uq::store_detail
