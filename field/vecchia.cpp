// Vecchia / nearest-neighbour conditional sampler (method vecchia): a sparse
// approximation of the Cholesky factor of rho^-1 (Vecchia 1988; with the maximin
// ordering of Guinness 2018 and Schaefer, Katzfuss & Owhadi 2021).
//
// Points are put in maximin order (each next point is the one farthest from those
// already chosen), and point k is drawn conditionally on its m nearest predecessors S:
//   x_k = b_k^T x_S + d_k u_k,  b_k = rho_SS^-1 rho_Sk,  d_k^2 = 1 - rho_kS b_k.
// Each conditional is exact; the approximation is to ignore predecessors outside S,
// which the screening effect makes small. Setup is O(n m^3), a draw O(n m), memory
// O(n m), for any kernel and any SOF. The realized covariance L L^T,
// L = (I - B)^-1 D, is not available entry-wise for free, so its errors are measured
// on sampled columns (two sparse triangular solves each).
#include "field/cell_grid.hpp"
#include "field/sampler_method.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>

namespace rftdem::field::detail {
namespace {

constexpr int kDefaultNeighbours = 40;
// Relative nugget on rho_SS: the Gaussian kernel at large SOF makes it numerically
// singular; 1e-10 keeps the conditional solve stable and costs ~1e-10 in covariance.
constexpr double kNugget = 1e-10;

std::vector<std::size_t> maximin_order(const PointSet& p, std::vector<double>& length) {
    const std::size_t n = p.size();
    const BoundingBox box = bounding_box(p);
    const double diagonal =
        std::sqrt(box.extent(0) * box.extent(0) + box.extent(1) * box.extent(1) +
                  box.extent(2) * box.extent(2));
    const double volume = std::max(box.extent(0), 1e-300) * std::max(box.extent(1), 1e-300) *
                          std::max(box.extent(2), 1e-300);
    CellGrid grid(p, 2.0 * std::cbrt(volume / static_cast<double>(n)));
    std::vector<double> dist(n, std::numeric_limits<double>::infinity());
    std::vector<char> selected(n, 0);
    // Max-heap on (distance to the chosen set, -index) with lazy deletion.
    using Entry = std::pair<double, std::size_t>;
    auto before = [](const Entry& a, const Entry& b) {
        return a.first < b.first || (a.first == b.first && a.second > b.second);
    };
    std::vector<Entry> heap;
    // Start from the point nearest the box centre.
    std::size_t first = 0;
    double best = std::numeric_limits<double>::infinity();
    for (std::size_t i = 0; i < n; ++i) {
        const double dx = p.x[i] - 0.5 * (box.lo[0] + box.hi[0]),
                     dy = p.y[i] - 0.5 * (box.lo[1] + box.hi[1]),
                     dz = p.z[i] - 0.5 * (box.lo[2] + box.hi[2]);
        const double d2 = dx * dx + dy * dy + dz * dz;
        if (d2 < best) best = d2, first = i;
    }
    heap.emplace_back(std::numeric_limits<double>::infinity(), first);
    std::vector<std::size_t> order;
    order.reserve(n);
    length.assign(n, 0);
    while (!heap.empty()) {
        std::pop_heap(heap.begin(), heap.end(), before);
        const auto [d, i] = heap.back();
        heap.pop_back();
        if (selected[i] || d != dist[i]) continue;
        selected[i] = 1;
        length[i] = std::min(d, diagonal);
        order.push_back(i);
        grid.for_each_within(p.x[i], p.y[i], p.z[i], length[i], [&](std::size_t j, double d2) {
            if (selected[j]) return;
            const double dj = std::sqrt(d2);
            if (dj < dist[j]) {
                dist[j] = dj;
                heap.emplace_back(dj, j);
                std::push_heap(heap.begin(), heap.end(), before);
            }
        });
    }
    if (order.size() != n) throw std::logic_error("vecchia: maximin ordering lost points");
    return order;
}

class Vecchia final : public SamplerMethod {
  public:
    Vecchia(const PointSet& points, const Kernel& kernel, const SamplerSettings& settings)
        : SamplerMethod(points.size()) {
        const auto start = std::chrono::steady_clock::now();
        const std::size_t n = points.size();
        const int m =
            settings.vecchia_neighbours > 0 ? settings.vecchia_neighbours : kDefaultNeighbours;
        std::vector<double> length;
        order_ = maximin_order(points, length);
        std::vector<std::size_t> position(n);
        for (std::size_t k = 0; k < n; ++k) position[order_[k]] = k;
        const double volume_cell =
            2.0 * std::cbrt(bounding_box(points).extent(0) * bounding_box(points).extent(1) *
                            std::max(bounding_box(points).extent(2), 1e-300) / double(n));
        CellGrid grid(points, std::max(volume_cell, 1e-300));
        offset_.assign(n + 1, 0);
        std::vector<std::pair<double, std::size_t>> found;
        Eigen::MatrixXd rss;
        Eigen::VectorXd rsk;
        conditional_sd_.resize(n);
        for (std::size_t k = 0; k < n; ++k) {
            const std::size_t i = order_[k];
            const std::size_t want = std::min<std::size_t>(m, k);
            double radius = 2.5 * length[i];
            found.clear();
            while (want > 0) {
                found.clear();
                grid.for_each_within(points.x[i], points.y[i], points.z[i], radius,
                                     [&](std::size_t j, double d2) {
                                         if (position[j] < k) found.emplace_back(d2, position[j]);
                                     });
                if (found.size() >= want) break;
                radius *= 2;
            }
            std::partial_sort(found.begin(), found.begin() + static_cast<long>(want), found.end());
            found.resize(want);
            const int s = static_cast<int>(want);
            rss.resize(s, s);
            rsk.resize(s);
            for (int a = 0; a < s; ++a) {
                const std::size_t pa = order_[found[a].second];
                rsk[a] = kernel.correlation(points.x[pa] - points.x[i], points.y[pa] - points.y[i],
                                            points.z[pa] - points.z[i]);
                rss(a, a) = 1.0 + kNugget;
                for (int b = 0; b < a; ++b) {
                    const std::size_t pb = order_[found[b].second];
                    rss(a, b) = rss(b, a) =
                        kernel.correlation(points.x[pa] - points.x[pb], points.y[pa] - points.y[pb],
                                           points.z[pa] - points.z[pb]);
                }
            }
            double variance = 1.0;
            if (s > 0) {
                Eigen::LLT<Eigen::MatrixXd> llt(rss);
                double nugget = kNugget;
                // Numerical singularity needs ~1e-10; a matrix that needs more than 1e-6 is
                // genuinely indefinite (the isotropic triangular kernel in 3-D): refuse.
                while (llt.info() != Eigen::Success && nugget < 1e-6) {
                    nugget *= 10;
                    rss.diagonal().array() += nugget;
                    llt.compute(rss);
                }
                if (llt.info() != Eigen::Success)
                    throw std::runtime_error(
                        "vecchia: the correlation of the " + std::to_string(s) +
                        " neighbours of point " + std::to_string(i) +
                        " is not positive definite (kernel '" + kernel.spec().name +
                        "'): the kernel is not a valid correlation in 3-D at this SOF");
                max_nugget_ = std::max(max_nugget_, nugget);
                const Eigen::VectorXd half = llt.matrixL().solve(rsk);
                const Eigen::VectorXd b = llt.matrixU().solve(half);
                variance = 1.0 - half.squaredNorm();
                if (variance < -1e-6)
                    throw std::runtime_error("vecchia: negative conditional variance at point " +
                                             std::to_string(i) + " (kernel '" + kernel.spec().name +
                                             "' is not positive definite here)");
                for (int a = 0; a < s; ++a) {
                    neighbour_.push_back(static_cast<std::uint32_t>(found[a].second));
                    weight_.push_back(b[a]);
                }
            }
            // The conditional variance is >= 0 in exact arithmetic; floor at 1e-12 if rounding
            // made it negative (the point is then a near-copy of its neighbours).
            conditional_sd_[k] = std::sqrt(std::max(variance, 1e-12));
            offset_[k + 1] = neighbour_.size();
        }
        report_.method = "vecchia";
        report_.neighbours = m;
        report_.jitter = max_nugget_;
        char buf[200];
        std::snprintf(buf, sizeof buf,
                      "maximin-ordered nearest-neighbour conditionals, %d neighbours, nugget <= "
                      "%.0e on rho_SS",
                      m, max_nugget_);
        report_.reason = buf;
        report_.memory_bytes =
            neighbour_.size() * (sizeof(std::uint32_t) + sizeof(double)) + n * 3 * sizeof(double);
        report_.setup_seconds = seconds_since(start);
    }

    std::size_t latent_size() const override { return size(); }

    // Latent u is indexed by point; x in maximin order, then scattered back to points.
    void apply(std::span<const double> latent, std::span<double> out) const override {
        std::vector<double> x(size());
        for (std::size_t k = 0; k < size(); ++k) x[k] = conditional_sd_[k] * latent[order_[k]];
        forward(x);
        for (std::size_t k = 0; k < size(); ++k) out[order_[k]] = x[k];
    }

    Eigen::MatrixXd covariance_columns(std::span<const std::size_t> columns) const override {
        const std::size_t n = size();
        std::vector<std::size_t> position(n);
        for (std::size_t k = 0; k < n; ++k) position[order_[k]] = k;
        Eigen::MatrixXd cov(n, columns.size());
        std::vector<double> w(n);
        for (std::size_t c = 0; c < columns.size(); ++c) {
            // w = (I - B)^-T e_q by backward substitution, then D^2 w, then (I - B)^-1.
            std::fill(w.begin(), w.end(), 0.0);
            w[position[columns[c]]] = 1.0;
            for (std::size_t k = n; k-- > 0;) {
                const double wk = w[k];
                if (wk == 0) continue;
                for (std::size_t e = offset_[k]; e < offset_[k + 1]; ++e)
                    w[neighbour_[e]] += weight_[e] * wk;
            }
            for (std::size_t k = 0; k < n; ++k) w[k] *= conditional_sd_[k] * conditional_sd_[k];
            forward(w);
            for (std::size_t k = 0; k < n; ++k) cov(order_[k], c) = w[k];
        }
        return cov;
    }

    bool variances(std::span<double>) const override { return false; }
    std::size_t error_columns(std::size_t requested) const override {
        return std::max<std::size_t>(requested, std::min<std::size_t>(size(), 256));
    }

  private:
    // x_k += sum_j b_kj x_j in order: applies (I - B)^-1.
    void forward(std::vector<double>& x) const {
        for (std::size_t k = 0; k < size(); ++k) {
            double sum = 0;
            for (std::size_t e = offset_[k]; e < offset_[k + 1]; ++e)
                sum += weight_[e] * x[neighbour_[e]];
            x[k] += sum;
        }
    }
    std::vector<std::size_t> order_;        // position -> point
    std::vector<std::size_t> offset_;       // CSR over positions
    std::vector<std::uint32_t> neighbour_;  // positions of the conditioning set
    std::vector<double> weight_;
    std::vector<double> conditional_sd_;
    double max_nugget_ = 0;
};

std::unique_ptr<SamplerMethod> make_vecchia(const PointSet& points, const Kernel& kernel,
                                            const SamplerSettings& settings) {
    if (points.size() > std::numeric_limits<std::uint32_t>::max())
        throw std::invalid_argument("vecchia: too many points");
    return std::make_unique<Vecchia>(points, kernel, settings);
}

}  // namespace

MethodEntry vecchia_method() {
    return {"vecchia", &make_vecchia, [](const PointSet& points, const Kernel& kernel) {
                // The error grows with the number of points inside one SOF-radius ball: with
                // more than ~60 (SOF >~ 2e-4 m at the mother cube's density) 40 neighbours
                // were measured to miss the 5 % correlation target, so go straight to 80.
                const BoundingBox box = bounding_box(points);
                const double volume = std::max(box.extent(0), 1e-300) *
                                      std::max(box.extent(1), 1e-300) *
                                      std::max(box.extent(2), 1e-300);
                const double sof = kernel.max_sof_m();
                const double per_ball = static_cast<double>(points.size()) * (4.0 / 3.0) *
                                        3.14159265358979 * sof * sof * sof / volume;
                std::vector<AutoCandidate> c;
                if (per_ball <= 60)
                    c.push_back({2, "vecchia(m=40)",
                                 [](SamplerSettings& s) { s.vecchia_neighbours = 40; }});
                c.push_back(
                    {3, "vecchia(m=80)", [](SamplerSettings& s) { s.vecchia_neighbours = 80; }});
                return c;
            }};
}

}  // namespace rftdem::field::detail
