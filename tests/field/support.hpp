#pragma once
// Shared statistics for the field tests.
#include "field/kernel.hpp"
#include "field/points.hpp"
#include "field/sampler.hpp"

#include <Eigen/Dense>
#include <catch2/catch.hpp>

#include <cmath>
#include <numeric>
#include <vector>

namespace rftdem::field {

// The exact correlation matrix of the points as an Eigen matrix (small n only).
inline Eigen::MatrixXd exact_matrix(const PointSet& p, const Kernel& k) {
    const auto c = correlation_matrix(p, k);
    return Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
        c.data(), static_cast<Eigen::Index>(p.size()), static_cast<Eigen::Index>(p.size()));
}

// Indices 0 .. n-1, for error measures over every point.
inline std::vector<std::size_t> all_points(std::size_t n) {
    std::vector<std::size_t> v(n);
    std::iota(v.begin(), v.end(), std::size_t{0});
    return v;
}

}  // namespace rftdem::field

namespace rftdem::field::test {

// The accuracy targets `auto` promises (field/README.md): mean variance error 1 %,
// worst point 1 %, correlation error 5 %, and the report says it met them. (The
// caller adds INFO(r.summary()).)
inline void check_auto_targets(const SamplerReport& r) {
    CHECK(r.met_targets);
    CHECK(r.mean_variance_error <= 0.01);
    CHECK(r.max_pointwise_variance_error <= 0.01);  // the default worst-point target
    CHECK(r.max_correlation_error <= 0.05);
}

struct Moments {
    double max_abs_mean = 0;  // worst point |sample mean|
    double max_var_dev = 0;   // worst point |sample variance - 1|
    double max_bin_dev = 0;   // worst distance bin |mean empirical corr - mean exact rho|
    int bins_used = 0;
};

// Draws `realizations` fields and compares per-point moments and the empirical
// correlation of point pairs, binned by SOF-scaled distance (10 bins on [0, 2.5]), with
// the kernel. Pairs (i, j) with i < j, every `pair_stride`-th point only.
inline Moments empirical_moments(const GaussianSampler& sampler, const PointSet& p,
                                 const Kernel& kernel, int realizations, std::uint64_t seed,
                                 std::size_t pair_stride = 1) {
    const std::size_t n = p.size();
    std::vector<double> sum(n, 0), sq(n, 0), field(n);
    std::vector<std::size_t> idx;
    for (std::size_t i = 0; i < n; i += pair_stride) idx.push_back(i);
    const std::size_t m = idx.size();
    std::vector<double> cross(m * m, 0);
    for (int r = 0; r < realizations; ++r) {
        sampler.draw(seed, r, 0, field);
        for (std::size_t i = 0; i < n; ++i) sum[i] += field[i], sq[i] += field[i] * field[i];
        for (std::size_t a = 0; a < m; ++a)
            for (std::size_t b = a + 1; b < m; ++b)
                cross[a * m + b] += field[idx[a]] * field[idx[b]];
    }
    Moments out;
    for (std::size_t i = 0; i < n; ++i) {
        const double mean = sum[i] / realizations;
        out.max_abs_mean = std::max(out.max_abs_mean, std::abs(mean));
        out.max_var_dev = std::max(out.max_var_dev, std::abs(sq[i] / realizations - 1.0));
    }
    const auto& s = kernel.spec().sof_m;
    const int bins = 10;
    std::vector<double> emp(bins, 0), exact(bins, 0);
    std::vector<int> count(bins, 0);
    for (std::size_t a = 0; a < m; ++a)
        for (std::size_t b = a + 1; b < m; ++b) {
            const std::size_t i = idx[a], j = idx[b];
            const double dx = p.x[i] - p.x[j], dy = p.y[i] - p.y[j], dz = p.z[i] - p.z[j];
            const double scaled = std::sqrt(dx * dx / (s[0] * s[0]) + dy * dy / (s[1] * s[1]) +
                                            dz * dz / (s[2] * s[2]));
            const int bin = static_cast<int>(scaled / 0.25);
            if (bin >= bins) continue;
            emp[bin] += cross[a * m + b] / realizations;
            exact[bin] += kernel.correlation(dx, dy, dz);
            ++count[bin];
        }
    for (int b = 0; b < bins; ++b)
        if (count[b] >= 20) {
            ++out.bins_used;
            out.max_bin_dev = std::max(out.max_bin_dev, std::abs(emp[b] - exact[b]) / count[b]);
        }
    return out;
}

}  // namespace rftdem::field::test
