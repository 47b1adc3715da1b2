// Separable Karhunen-Loeve expansion on the points' bounding box (method kl_tensor).
//
// For a separable kernel rho = f_x(dx) f_y(dy) f_z(dz) (the Gaussian of docs/model.md 4) the
// correlation operator on a box B = I_x x I_y x I_z (uniform probability measure) is the
// tensor product of three 1-D operators, so its eigenpairs are products of 1-D ones:
//   lambda_ijl = lambda_i^x lambda_j^y lambda_l^z,  phi_ijl(p) = phi_i(x) phi_j(y) phi_l(z).
// Each 1-D eigenproblem is solved by the Nystrom method on Gauss-Legendre nodes (a q x q
// dense symmetric eigenproblem, q ~ 100) and its eigenfunctions are extended to the
// points' coordinates by the Nystrom formula. No n x n matrix is ever formed: setup is
// O(n q m1) and a draw O(n M) for M kept modes.
//
// Truncation keeps every mode with lambda_ijl >= t, the largest threshold t for which
// the pointwise variance error 1 - sum_kept lambda phi(p)^2 meets both targets (mean and
// worst point). The error is exact per point (up to the Nystrom error of the 1-D
// problems, < 1e-9 here), and by Cauchy-Schwarz on the PSD remainder the correlation
// error of any pair is at most sqrt(e_p e_q) <= the worst pointwise error.
#include "field/sampler_method.hpp"

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <stdexcept>

namespace rftdem::field::detail {
namespace {

constexpr double kRelativeEigenFloor = 1e-13;  // 1-D modes below this share are dropped
// n * M above this: too slow per draw (> ~0.8 s on one core). One draw serves every particle
// size of a realization, whose crushes cost 100 s and more; the budget lets kl_tensor hold the
// worst point to 1 % down to SOF 1.3e-4 m on the 28,844 ball centres, where vecchia takes over.
constexpr double kDrawBudgetFlops = 2.5e9;

// Gauss-Legendre nodes and weights on [a, b], weights normalised to sum 1.
void gauss_legendre(int q, double a, double b, Eigen::VectorXd& nodes, Eigen::VectorXd& weights) {
    nodes.resize(q);
    weights.resize(q);
    for (int i = 0; i < q; ++i) {
        double x = std::cos(std::numbers::pi * (i + 0.75) / (q + 0.5));
        double dp = 1;
        for (int iter = 0; iter < 100; ++iter) {
            double p0 = 1, p1 = x;
            for (int k = 2; k <= q; ++k) {
                const double p2 = ((2.0 * k - 1) * x * p1 - (k - 1.0) * p0) / k;
                p0 = p1;
                p1 = p2;
            }
            if (q == 1) p1 = x, p0 = 1;
            dp = q * (x * p1 - p0) / (x * x - 1);
            const double dx = p1 / dp;
            x -= dx;
            if (std::abs(dx) < 1e-16) break;
        }
        nodes[i] = 0.5 * (a + b) + 0.5 * (b - a) * x;
        weights[i] = 1.0 / ((1 - x * x) * dp * dp);  // (2 / ((1-x^2) P'^2)) / 2
    }
    weights /= weights.sum();
}

struct Axis {
    Eigen::VectorXd lambda;     // descending, sum <= 1
    Eigen::VectorXd nodes;      // Gauss-Legendre nodes on the interval
    Eigen::MatrixXd extension;  // q x modes: Nystrom extension weights
    Eigen::MatrixXd phi;        // n x modes: eigenfunctions at the points (unit L2 on the interval)
};

// The 1-D eigenproblem alone (no points): q x q, q ~ 8 L / SOF + 32.
Axis solve_axis(const Kernel& kernel, int axis, double lo, double hi) {
    const double sof = kernel.spec().sof_m[axis];
    const double length = hi - lo;
    const int q = std::clamp(static_cast<int>(std::ceil(8.0 * length / sof)) + 32, 32, 600);
    Eigen::VectorXd t, w;
    gauss_legendre(q, lo, hi, t, w);
    const Eigen::VectorXd sw = w.cwiseSqrt();
    Eigen::MatrixXd a(q, q);
    for (int i = 0; i < q; ++i)
        for (int j = 0; j < q; ++j)
            a(i, j) = sw[i] * kernel.correlation_1d(axis, t[i] - t[j]) * sw[j];
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(a);
    if (eig.info() != Eigen::Success) throw std::runtime_error("kl_tensor: 1-D eigensolver failed");
    // Eigen sorts ascending; take the largest first.
    const double top = eig.eigenvalues()[q - 1];
    int modes = 0;
    while (modes < q && eig.eigenvalues()[q - 1 - modes] > kRelativeEigenFloor * top) ++modes;
    Axis out;
    out.nodes = t;
    out.lambda.resize(modes);
    // Nystrom extension: phi_k(x) = (1/lambda_k) sum_j w_j f(x - t_j) phi_k(t_j),
    // with phi_k(t_j) = v_jk / sqrt(w_j).
    out.extension.resize(q, modes);
    for (int k = 0; k < modes; ++k) {
        const double lambda = eig.eigenvalues()[q - 1 - k];
        out.lambda[k] = lambda;
        out.extension.col(k) = sw.cwiseProduct(eig.eigenvectors().col(q - 1 - k)) / lambda;
    }
    return out;
}

void extend_to_points(const Kernel& kernel, int axis, const std::vector<double>& coord, Axis& ax) {
    const std::size_t n = coord.size();
    const auto q = ax.nodes.size();
    Eigen::MatrixXd f(n, q);
    for (Eigen::Index j = 0; j < q; ++j)
        for (std::size_t p = 0; p < n; ++p)
            f(p, j) = kernel.correlation_1d(axis, coord[p] - ax.nodes[j]);
    ax.phi = f * ax.extension;
}

// The fewest product modes lambda_i lambda_j lambda_l whose sum reaches `target`, from
// the 1-D spectra alone: bisection on the threshold, counting by binary search over l.
double modes_for_captured_variance(const Eigen::VectorXd& lx, const Eigen::VectorXd& ly,
                                   const Eigen::VectorXd& lz, double target) {
    std::vector<double> prefix(lz.size() + 1, 0.0);
    for (Eigen::Index l = 0; l < lz.size(); ++l) prefix[l + 1] = prefix[l] + lz[l];
    auto count_sum = [&](double t, double& sum) {
        double count = 0;
        sum = 0;
        for (Eigen::Index i = 0; i < lx.size(); ++i)
            for (Eigen::Index j = 0; j < ly.size(); ++j) {
                const double lij = lx[i] * ly[j];
                // lz is descending: the l with lij * lz[l] >= t form a prefix.
                const double* begin = lz.data();
                const double* end = begin + lz.size();
                const auto d = std::upper_bound(begin, end, t / lij, std::greater<>()) - begin;
                count += static_cast<double>(d);
                sum += lij * prefix[d];
            }
        return count;
    };
    double lo = std::log(1e-16), hi = std::log(lx[0] * ly[0] * lz[0]) + 1e-12, sum = 0;
    double count_at_lo = count_sum(std::exp(lo), sum);
    if (sum < target) return count_at_lo;  // unreachable target: report what all modes give
    for (int iter = 0; iter < 60; ++iter) {
        const double mid = 0.5 * (lo + hi);
        const double c = count_sum(std::exp(mid), sum);
        if (sum >= target)
            lo = mid, count_at_lo = c;
        else
            hi = mid;
    }
    return count_at_lo;
}

class TensorKL final : public SamplerMethod {
  public:
    TensorKL(const PointSet& points, const Kernel& kernel, const SamplerSettings& settings)
        : SamplerMethod(points.size()) {
        if (!kernel.separable())
            throw std::invalid_argument(
                "kl_tensor: kernel '" + kernel.spec().name +
                "' is not separable (only gaussian is); use kl, cholesky or vecchia");
        const auto start = std::chrono::steady_clock::now();
        const std::size_t n = points.size();
        const BoundingBox box = bounding_box(points);
        const std::vector<double>* coords[3] = {&points.x, &points.y, &points.z};
        Axis axes[3];
        for (int a = 0; a < 3; ++a) axes[a] = solve_axis(kernel, a, box.lo[a], box.hi[a]);
        const Eigen::VectorXd& lx = axes[0].lambda;
        const Eigen::VectorXd& ly = axes[1].lambda;
        const Eigen::VectorXd& lz = axes[2].lambda;
        // Cheap lower bound before touching the points: the mean variance error of the best
        // M modes on the box is 1 - (sum of the M largest products); if even that needs a
        // draw over budget, stop now.
        if (settings.kl_modes == 0) {
            const double needed =
                modes_for_captured_variance(lx, ly, lz, 1.0 - settings.variance_error);
            if (static_cast<double>(n) * needed > kDrawBudgetFlops)
                throw std::runtime_error(
                    "kl_tensor: at least " + std::to_string(static_cast<long>(needed)) +
                    " modes needed for " + std::to_string(n) +
                    " points: a draw would exceed ~0.8 s (2.5e9 multiply-adds)");
        }
        for (int a = 0; a < 3; ++a) extend_to_points(kernel, a, *coords[a], axes[a]);
        nx_ = static_cast<int>(lx.size());
        ny_ = static_cast<int>(ly.size());
        nz_ = static_cast<int>(lz.size());

        // Prefix sums over l of lambda_l phi_l(z_p)^2, per point.
        Eigen::MatrixXd prefix_z(n, nz_ + 1);
        prefix_z.col(0).setZero();
        for (int l = 0; l < nz_; ++l)
            prefix_z.col(l + 1) =
                prefix_z.col(l) + lz[l] * axes[2].phi.col(l).array().square().matrix();
        const Eigen::ArrayXXd sx = axes[0].phi.array().square();
        const Eigen::ArrayXXd sy = axes[1].phi.array().square();

        // Candidate thresholds: the products lambda_i lambda_j lambda_l, descending.
        std::vector<double> candidates;
        for (int i = 0; i < nx_; ++i)
            for (int j = 0; j < ny_; ++j) {
                const double lij = lx[i] * ly[j];
                for (int l = 0; l < nz_ && lij * lz[l] > 1e-14; ++l)
                    candidates.push_back(lij * lz[l]);
            }
        std::sort(candidates.begin(), candidates.end(), std::greater<>());
        // Variances of the modes kept at threshold t; returns the mode count.
        Eigen::VectorXd variance(n);
        auto evaluate = [&](double t, std::vector<int>& depth) {
            depth.assign(static_cast<std::size_t>(nx_) * ny_, 0);
            variance.setZero();
            long total = 0;
            for (int i = 0; i < nx_; ++i)
                for (int j = 0; j < ny_; ++j) {
                    const double lij = lx[i] * ly[j];
                    int d = 0;
                    while (d < nz_ && lij * lz[d] >= t) ++d;
                    depth[i * ny_ + j] = d;
                    total += d;
                    if (d == 0) continue;
                    for (std::size_t p = 0; p < n; ++p)
                        variance[p] += lij * sx(p, i) * sy(p, j) * prefix_z(p, d);
                }
            return total;
        };
        auto meets = [&]() {
            const double mean = (1.0 - variance.array()).abs().mean();
            const double worst = (1.0 - variance.array()).abs().maxCoeff();
            return mean <= settings.variance_error &&
                   (settings.normalize_variance || worst <= settings.pointwise_variance_error);
        };
        std::vector<int> depth;
        std::size_t chosen = candidates.size() - 1;
        if (settings.kl_modes > 0) {
            chosen = std::min<std::size_t>(settings.kl_modes, candidates.size()) - 1;
        } else {
            evaluate(candidates.back(), depth);
            if (!meets())
                throw std::runtime_error("kl_tensor: even " + std::to_string(candidates.size()) +
                                         " modes miss the variance error target");
            std::size_t lo = 0, hi = candidates.size() - 1;  // hi meets
            while (lo < hi) {
                const std::size_t mid = (lo + hi) / 2;
                evaluate(candidates[mid], depth);
                if (meets())
                    hi = mid;
                else
                    lo = mid + 1;
            }
            chosen = hi;
        }
        modes_ = evaluate(candidates[chosen], depth);
        if (static_cast<double>(n) * modes_ > kDrawBudgetFlops && settings.kl_modes == 0)
            throw std::runtime_error("kl_tensor: needs " + std::to_string(modes_) + " modes for " +
                                     std::to_string(n) +
                                     " points: a draw would exceed ~0.8 s (2.5e9 multiply-adds)");
        // Pairs (i, j) with their depth and offset into the latent vector.
        for (int i = 0; i < nx_; ++i)
            for (int j = 0; j < ny_; ++j)
                if (const int d = depth[i * ny_ + j]; d > 0) blocks_.push_back({i, j, d, 0});
        long offset = 0;
        for (auto& b : blocks_) b.offset = offset, offset += b.depth;
        // Scaled eigenfunctions sqrt(lambda) phi, row-major for contiguous per-point access.
        for (int a = 0; a < 3; ++a)
            scaled_[a] = axes[a].phi * axes[a].lambda.cwiseSqrt().asDiagonal();
        scaled_z_rows_ = scaled_[2];
        captured_ = 0;
        for (const auto& b : blocks_)
            for (int l = 0; l < b.depth; ++l) captured_ += lx[b.i] * ly[b.j] * lz[l];
        variance_ = variance;
        scale_ = Eigen::VectorXd::Ones(n);
        if (settings.normalize_variance) scale_ = variance.cwiseSqrt().cwiseInverse();

        report_.method = "kl_tensor";
        report_.modes = static_cast<int>(modes_);
        report_.captured_variance = captured_;
        char buf[320];
        std::snprintf(buf, sizeof buf,
                      "separable KL on the bounding box: 1-D Nystrom eigenproblems with %d x %d x "
                      "%d modes, %ld 3-D "
                      "modes kept (lambda >= %.2e), %.4f of the box variance%s",
                      nx_, ny_, nz_, modes_, candidates[chosen], captured_,
                      settings.normalize_variance ? "; each point rescaled to unit variance" : "");
        report_.reason = buf;
        report_.memory_bytes =
            sizeof(double) * (n * (nx_ + ny_ + nz_) + 2 * n) + blocks_.size() * sizeof(Block);
        report_.setup_seconds = seconds_since(start);
    }

    std::size_t latent_size() const override { return static_cast<std::size_t>(modes_); }

    void apply(std::span<const double> latent, std::span<double> out) const override {
        const std::size_t n = size();
        const Eigen::MatrixXd& fx = scaled_[0];
        const Eigen::MatrixXd& fy = scaled_[1];
        const RowMatrix& fz = scaled_z_rows();
        for (std::size_t p = 0; p < n; ++p) {
            const double* z = fz.data() + p * static_cast<std::size_t>(nz_);
            double sum = 0;
            for (const Block& b : blocks_) {
                const double* xi = latent.data() + b.offset;
                double dot = 0;
                for (int l = 0; l < b.depth; ++l) dot += z[l] * xi[l];
                sum += fx(p, b.i) * fy(p, b.j) * dot;
            }
            out[p] = scale_[p] * sum;
        }
    }

    Eigen::MatrixXd covariance_columns(std::span<const std::size_t> columns) const override {
        Eigen::MatrixXd cov(size(), columns.size());
        std::vector<double> coefficient(modes_);
        const RowMatrix& fz = scaled_z_rows();
        for (std::size_t c = 0; c < columns.size(); ++c) {
            const std::size_t q = columns[c];
            for (const Block& b : blocks_)
                for (int l = 0; l < b.depth; ++l)
                    coefficient[b.offset + l] = scaled_[0](q, b.i) * scaled_[1](q, b.j) * fz(q, l);
            apply(coefficient, std::span<double>(cov.col(c).data(), size()));
            cov.col(c) *= scale_[q];
        }
        return cov;
    }

    bool variances(std::span<double> out) const override {
        for (std::size_t p = 0; p < size(); ++p) out[p] = variance_[p] * scale_[p] * scale_[p];
        return true;
    }
    // A column costs n M: keep the check to ~2e9 multiply-adds (about a second).
    std::size_t error_columns(std::size_t requested) const override {
        const double affordable = 2e9 / (static_cast<double>(size()) * std::max<long>(modes_, 1));
        return std::clamp<std::size_t>(static_cast<std::size_t>(affordable), 8,
                                       std::max<std::size_t>(requested, 8));
    }

  private:
    using RowMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
    const RowMatrix& scaled_z_rows() const { return scaled_z_rows_; }
    struct Block {
        int i, j, depth;
        long offset;
    };
    int nx_ = 0, ny_ = 0, nz_ = 0;
    long modes_ = 0;
    double captured_ = 0;
    std::vector<Block> blocks_;
    Eigen::MatrixXd scaled_[3];
    RowMatrix scaled_z_rows_;  // scaled_[2] row-major, for contiguous per-point dots
    Eigen::VectorXd variance_, scale_;
};

std::unique_ptr<SamplerMethod> make_kl_tensor(const PointSet& points, const Kernel& kernel,
                                              const SamplerSettings& settings) {
    return std::make_unique<TensorKL>(points, kernel, settings);
}

}  // namespace

MethodEntry kl_tensor_method() {
    // The cheapest where it applies: separable kernels only.
    return {"kl_tensor", &make_kl_tensor, [](const PointSet&, const Kernel& kernel) {
                return kernel.separable() ? std::vector<AutoCandidate>{{1, "kl_tensor"}}
                                          : std::vector<AutoCandidate>{};
            }};
}

}  // namespace rftdem::field::detail
