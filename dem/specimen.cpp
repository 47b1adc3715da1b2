#include "dem/specimen.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <utility>
#include <stdexcept>
#include <string>

namespace rftdem::dem {

Specimen carve(const Packing& p, double diameter_m, double bond_gap_ratio) {
    const double side = p.cell_side_m > 0 ? p.cell_side_m : p.params.side_m;
    if (!(diameter_m > 0) || diameter_m > side)
        throw std::invalid_argument("carve: particle diameter " + std::to_string(diameter_m) +
                                    " m must be in (0, cube side " + std::to_string(side) + " m]");
    if (!(bond_gap_ratio >= 0)) throw std::invalid_argument("carve: bond gap ratio must be >= 0");
    Specimen s;
    s.diameter_m = diameter_m;
    const double c = 0.5 * side, r2 = 0.25 * diameter_m * diameter_m;
    std::vector<int> chosen;
    for (std::size_t i = 0; i < p.x.size(); ++i) {
        const double dx = p.x[i] - c, dy = p.y[i] - c, dz = p.z[i] - c;
        if (dx * dx + dy * dy + dz * dz <= r2) chosen.push_back(static_cast<int>(i));
    }
    // Order the balls along a Morton (Z-order) curve, so balls close in space are close
    // in memory: the bond and contact kernels gather from a few cache lines.
    auto spread = [](std::uint64_t v) {  // 10 bits -> every third bit
        v &= 0x3ff;
        v = (v | (v << 16)) & 0x30000ff;
        v = (v | (v << 8)) & 0x300f00f;
        v = (v | (v << 4)) & 0x30c30c3;
        v = (v | (v << 2)) & 0x9249249;
        return v;
    };
    auto morton_cell = [&](double v) {
        return static_cast<std::uint64_t>(
            std::clamp((v - c + 0.5 * diameter_m) / diameter_m, 0.0, 1.0) * 1023.0);
    };
    std::vector<std::pair<std::uint64_t, int>> keyed;
    keyed.reserve(chosen.size());
    for (int i : chosen)
        keyed.push_back({spread(morton_cell(p.x[i])) | (spread(morton_cell(p.y[i])) << 1) |
                             (spread(morton_cell(p.z[i])) << 2),
                         i});
    std::sort(keyed.begin(), keyed.end());
    for (const auto& [key, i] : keyed) {
        s.mother_index.push_back(i);
        s.x.push_back(p.x[i] - c);
        s.y.push_back(p.y[i] - c);
        s.z.push_back(p.z[i] - c);
        s.radius.push_back(p.radius[i]);
    }
    const int n = static_cast<int>(s.x.size());
    if (n == 0) return s;
    // Cell grid over the particle; cell >= bonding reach so neighbours are adjacent cells.
    const double rmax = *std::max_element(s.radius.begin(), s.radius.end());
    const double cell = 2.0 * rmax * (1.0 + bond_gap_ratio);
    const double lo = -0.5 * diameter_m - rmax;
    const int m = std::max(1, static_cast<int>((diameter_m + 2 * rmax) / cell) + 1);
    auto idx = [&](double v) { return std::clamp(static_cast<int>((v - lo) / cell), 0, m - 1); };
    std::vector<int> head(static_cast<std::size_t>(m) * m * m, -1), next(n, -1);
    for (int i = n - 1; i >= 0; --i) {
        const std::size_t k =
            (static_cast<std::size_t>(idx(s.z[i])) * m + idx(s.y[i])) * m + idx(s.x[i]);
        next[i] = head[k];
        head[k] = i;
    }
    std::vector<int> partners;
    for (int i = 0; i < n; ++i) {
        const int cx = idx(s.x[i]), cy = idx(s.y[i]), cz = idx(s.z[i]);
        partners.clear();
        for (int z = std::max(0, cz - 1); z <= std::min(m - 1, cz + 1); ++z)
            for (int y = std::max(0, cy - 1); y <= std::min(m - 1, cy + 1); ++y)
                for (int x = std::max(0, cx - 1); x <= std::min(m - 1, cx + 1); ++x)
                    for (int j = head[(static_cast<std::size_t>(z) * m + y) * m + x]; j >= 0;
                         j = next[j]) {
                        if (j <= i) continue;
                        const double reach = (1.0 + bond_gap_ratio) * (s.radius[i] + s.radius[j]);
                        const double dx = s.x[j] - s.x[i], dy = s.y[j] - s.y[i],
                                     dz = s.z[j] - s.z[i];
                        if (dx * dx + dy * dy + dz * dz < reach * reach) partners.push_back(j);
                    }
        std::sort(partners.begin(), partners.end());
        for (int j : partners) {
            s.bond_a.push_back(i);
            s.bond_b.push_back(j);
        }
    }
    return s;
}

Specimen rotated(const Specimen& sp, const std::array<double, 9>& r) {
    Specimen out = sp;
    for (std::size_t i = 0; i < sp.ball_count(); ++i) {
        const double x = sp.x[i], y = sp.y[i], z = sp.z[i];
        out.x[i] = r[0] * x + r[1] * y + r[2] * z;
        out.y[i] = r[3] * x + r[4] * y + r[5] * z;
        out.z[i] = r[6] * x + r[7] * y + r[8] * z;
    }
    return out;
}

}  // namespace rftdem::dem
