// Cholesky sampler (docs/model.md 4: N = L U, rho = L L^T), dense or sparse.
//  - dense: Eigen LLT in place. The Gaussian kernel with a SOF large against the point
//    spacing makes rho numerically singular; we then add the smallest diagonal jitter
//    of the ladder 1e-14, 1e-13, ... that lets the factorisation succeed, and report it
//    (the realized covariance is rho + jitter I).
//  - sparse: when rho is nearly the identity (SOF well below the extent), entries with
//    |rho| < kDropTolerance are dropped and the matrix is factored by Eigen's
//    SimplicialLLT with AMD ordering; dropped entries bound the correlation error.
#include "field/cell_grid.hpp"
#include "field/sampler_method.hpp"

#include <Eigen/Sparse>
#include <Eigen/SparseCholesky>

#include <Eigen/Eigenvalues>

#include <cmath>
#include <cstdio>
#include <stdexcept>

namespace rftdem::field::detail {
namespace {

constexpr double kDropTolerance = 1e-10;
constexpr double kMaxJitter = 1e-1;
// Dense: beyond this jitter rho is treated as indefinite and its eigenvalues are clipped.
constexpr double kMaxDenseJitter = 1e-6;
// Sparse when the kept entries are below this fraction of n^2.
constexpr double kSparseDensity = 0.05;

double next_jitter(double jitter) { return jitter == 0 ? 1e-14 : jitter * 10; }

std::string jitter_reason(double jitter) {
    if (jitter == 0) return "factorised without jitter";
    char buf[96];
    std::snprintf(buf, sizeof buf, "numerically singular: added diagonal jitter %.0e", jitter);
    return buf;
}

class DenseCholesky final : public SamplerMethod {
  public:
    DenseCholesky(const PointSet& points, const Kernel& kernel) : SamplerMethod(points.size()) {
        const auto start = std::chrono::steady_clock::now();
        const std::size_t n = points.size();
        factor_.resize(n, n);
        double jitter = 0;
        bool factored = false;
        for (; jitter <= kMaxDenseJitter; jitter = next_jitter(jitter)) {
            fill(points, kernel, jitter);
            Eigen::LLT<Eigen::Ref<Eigen::MatrixXd>> llt(factor_);
            if (llt.info() == Eigen::Success) {
                factored = true;
                break;
            }
        }
        report_.method = "cholesky";
        if (factored) {
            factor_.triangularView<Eigen::StrictlyUpper>().setZero();
            lower_triangular_ = true;
            report_.reason = "dense LLT; " + jitter_reason(jitter);
            report_.jitter = jitter;
        } else {
            clip_eigenvalues(points, kernel);
        }
        report_.memory_bytes = n * n * sizeof(double);
        report_.setup_seconds = seconds_since(start);
    }
    std::size_t latent_size() const override { return size(); }
    void apply(std::span<const double> latent, std::span<double> out) const override {
        Eigen::Map<const Eigen::VectorXd> u(latent.data(), latent.size());
        Eigen::Map<Eigen::VectorXd> x(out.data(), out.size());
        if (lower_triangular_)
            x.noalias() = factor_.triangularView<Eigen::Lower>() * u;
        else
            x.noalias() = factor_ * u;
    }
    Eigen::MatrixXd covariance_columns(std::span<const std::size_t> columns) const override {
        Eigen::MatrixXd rows(size(), columns.size());
        for (std::size_t c = 0; c < columns.size(); ++c)
            rows.col(c) = factor_.row(columns[c]).transpose();
        if (lower_triangular_) return factor_.triangularView<Eigen::Lower>() * rows;
        return factor_ * rows;
    }
    bool variances(std::span<double> out) const override {
        for (std::size_t i = 0; i < size(); ++i) out[i] = factor_.row(i).squaredNorm();
        return true;
    }

  private:
    // rho is indefinite (not merely singular): the isotropic triangular kernel in 3-D is an
    // example. Use the nearest positive semi-definite matrix in the Frobenius norm,
    // V max(Lambda, 0) V^T, with its rows rescaled to unit variance; factor V sqrt(Lambda+).
    void clip_eigenvalues(const PointSet& points, const Kernel& kernel) {
        fill(points, kernel, 0.0);
        factor_.triangularView<Eigen::StrictlyUpper>() = factor_.transpose();
        Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eigen(factor_);
        if (eigen.info() != Eigen::Success)
            throw std::runtime_error(
                "cholesky: eigendecomposition of the indefinite correlation matrix failed");
        const Eigen::VectorXd lambda = eigen.eigenvalues();
        const double clipped = -lambda.minCoeff();
        const Eigen::Index negative = (lambda.array() < 0).count();
        factor_ = eigen.eigenvectors() * lambda.cwiseMax(0.0).cwiseSqrt().asDiagonal();
        for (Eigen::Index i = 0; i < factor_.rows(); ++i) factor_.row(i) /= factor_.row(i).norm();
        lower_triangular_ = false;
        char buf[200];
        std::snprintf(buf, sizeof buf,
                      "dense; rho is indefinite (most negative eigenvalue %.2e, %ld negative): "
                      "eigenvalues clipped to 0 and rows rescaled to unit variance",
                      -clipped, static_cast<long>(negative));
        report_.reason = buf;
    }
    void fill(const PointSet& p, const Kernel& kernel, double jitter) {
        const std::size_t n = p.size();
        for (std::size_t j = 0; j < n; ++j) {
            factor_(j, j) = 1.0 + jitter;
            for (std::size_t i = j + 1; i < n; ++i)
                factor_(i, j) =
                    kernel.correlation(p.x[i] - p.x[j], p.y[i] - p.y[j], p.z[i] - p.z[j]);
        }
    }
    Eigen::MatrixXd factor_;  // lower triangle = L, or a full square root after clipping
    bool lower_triangular_ = true;
};

class SparseCholesky final : public SamplerMethod {
  public:
    using SpMat = Eigen::SparseMatrix<double, Eigen::ColMajor, long>;
    SparseCholesky(const PointSet& points, const Kernel& kernel,
                   std::vector<Eigen::Triplet<double, long>> lower)
        : SamplerMethod(points.size()) {
        const auto start = std::chrono::steady_clock::now();
        const auto n = static_cast<long>(points.size());
        SpMat a(n, n);
        a.setFromTriplets(lower.begin(), lower.end());
        lower.clear();
        lower.shrink_to_fit();
        double jitter = 0;
        Eigen::SimplicialLLT<SpMat, Eigen::Lower, Eigen::AMDOrdering<long>> llt;
        llt.analyzePattern(a);
        for (;;) {
            llt.factorize(a);
            if (llt.info() == Eigen::Success) break;
            const double next = next_jitter(jitter);
            if (next > kMaxJitter)
                throw std::runtime_error(
                    "cholesky (sparse): the thresholded correlation matrix of " +
                    std::to_string(n) + " points (kernel '" + kernel.spec().name +
                    "') is not positive definite even with diagonal jitter 0.1");
            for (long i = 0; i < n; ++i) a.coeffRef(i, i) += next - jitter;
            jitter = next;
        }
        factor_ = llt.matrixL();
        permutation_ = llt.permutationP();
        inverse_permutation_ = llt.permutationPinv();
        report_.method = "cholesky";
        char buf[160];
        std::snprintf(
            buf, sizeof buf,
            "sparse SimplicialLLT (AMD) on rho with |rho| < %.0e dropped (%ld entries in L); ",
            kDropTolerance, static_cast<long>(factor_.nonZeros()));
        report_.reason = buf + jitter_reason(jitter);
        report_.jitter = jitter;
        report_.memory_bytes =
            static_cast<std::size_t>(factor_.nonZeros()) * (sizeof(double) + sizeof(long));
        report_.setup_seconds = seconds_since(start);
    }
    std::size_t latent_size() const override { return size(); }
    // rho ~ P^T L L^T P, so x = P^T L u has covariance P^T L L^T P.
    void apply(std::span<const double> latent, std::span<double> out) const override {
        Eigen::Map<const Eigen::VectorXd> u(latent.data(), latent.size());
        Eigen::Map<Eigen::VectorXd> x(out.data(), out.size());
        Eigen::VectorXd lu = factor_ * u;
        x = inverse_permutation_ * lu;
    }
    Eigen::MatrixXd covariance_columns(std::span<const std::size_t> columns) const override {
        Eigen::MatrixXd e = Eigen::MatrixXd::Zero(size(), columns.size());
        for (std::size_t c = 0; c < columns.size(); ++c) e(columns[c], c) = 1.0;
        Eigen::MatrixXd pe = permutation_ * e;
        Eigen::MatrixXd lt = factor_.transpose() * pe;
        Eigen::MatrixXd llt = factor_ * lt;
        return inverse_permutation_ * llt;
    }
    bool variances(std::span<double> out) const override {
        Eigen::VectorXd row_norm = Eigen::VectorXd::Zero(size());
        for (long k = 0; k < factor_.outerSize(); ++k)
            for (SpMat::InnerIterator it(factor_, k); it; ++it)
                row_norm[it.row()] += it.value() * it.value();
        Eigen::VectorXd v = inverse_permutation_ * row_norm;
        for (std::size_t i = 0; i < size(); ++i) out[i] = v[i];
        return true;
    }

  private:
    SpMat factor_;
    Eigen::PermutationMatrix<Eigen::Dynamic, Eigen::Dynamic, long> permutation_,
        inverse_permutation_;
};

std::unique_ptr<SamplerMethod> make_cholesky(const PointSet& points, const Kernel& kernel,
                                             const SamplerSettings&) {
    const std::size_t n = points.size();
    // Count the entries above the drop tolerance; stop early once the matrix is clearly dense.
    const double radius = kernel.support_radius_m(kDropTolerance);
    const BoundingBox box = bounding_box(points);
    const double diagonal =
        std::sqrt(box.extent(0) * box.extent(0) + box.extent(1) * box.extent(1) +
                  box.extent(2) * box.extent(2));
    if (radius < 0.5 * diagonal && n > 500) {
        const auto start = std::chrono::steady_clock::now();
        CellGrid grid(points, radius);
        std::vector<Eigen::Triplet<double, long>> lower;
        const double dense_limit =
            kSparseDensity * 0.5 * static_cast<double>(n) * static_cast<double>(n);
        bool sparse = true;
        for (std::size_t j = 0; j < n && sparse; ++j) {
            grid.for_each_within(
                points.x[j], points.y[j], points.z[j], radius, [&](std::size_t i, double) {
                    if (i < j) return;
                    const double rho =
                        kernel.correlation(points.x[i] - points.x[j], points.y[i] - points.y[j],
                                           points.z[i] - points.z[j]);
                    if (i == j || std::abs(rho) >= kDropTolerance)
                        lower.emplace_back(static_cast<long>(i), static_cast<long>(j), rho);
                });
            if (static_cast<double>(lower.size()) > dense_limit) sparse = false;
        }
        if (sparse) {
            auto method = std::make_unique<SparseCholesky>(points, kernel, std::move(lower));
            method->mutable_report().setup_seconds = seconds_since(start);
            return method;
        }
    }
    return std::make_unique<DenseCholesky>(points, kernel);
}

}  // namespace

MethodEntry cholesky_method() {
    // auto takes Cholesky below its dense limit by its own rule, and never above it.
    return {"cholesky", &make_cholesky,
            [](const PointSet&, const Kernel&) { return std::vector<AutoCandidate>{}; }};
}

}  // namespace rftdem::field::detail
