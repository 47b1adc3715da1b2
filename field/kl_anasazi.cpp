// Truncated Karhunen-Loeve expansion with Trilinos Anasazi (docs/model.md 4:
// N = sum_k sqrt(lambda_k) phi_k xi_k), discrete on the points: the eigenpairs of the
// n x n correlation matrix, found by Block Krylov-Schur on a matrix-free Epetra_Operator
// that evaluates kernel rows on the fly (n^2 numbers are never stored). Works for any
// kernel. The only translation unit with Trilinos headers.
#include "field/sampler_method.hpp"

#include <AnasaziBasicEigenproblem.hpp>
#include <AnasaziBlockKrylovSchurSolMgr.hpp>
#include <AnasaziEpetraAdapter.hpp>
#include <Epetra_Map.h>
#include <Epetra_MultiVector.h>
#include <Epetra_Operator.h>
#include <Epetra_SerialComm.h>
#include <Teuchos_ParameterList.hpp>
#include <Teuchos_RCP.hpp>

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numeric>
#include <stdexcept>

namespace rftdem::field::detail {
namespace {

// y = rho x for a block of vectors, rho evaluated in row panels of kPanel rows.
class CorrelationOperator final : public Epetra_Operator {
  public:
    CorrelationOperator(const PointSet& points, const Kernel& kernel, const Epetra_Map& map)
        : points_(points), kernel_(kernel), map_(map) {
        // n <= 11,585: store rho once (<= 1 GiB, only during setup) instead of re-evaluating
        // the kernel per apply: block applies become one GEMM (the 1.8 mm particle, 11,000
        // balls, fits).
        const std::size_t n = points.size();
        if (n * n * sizeof(double) <= kStoreBytes) {
            stored_.resize(static_cast<Eigen::Index>(n), static_cast<Eigen::Index>(n));
            for (std::size_t j = 0; j < n; ++j)
                for (std::size_t i = 0; i < n; ++i)
                    stored_(i, j) = i == j ? 1.0
                                           : kernel.correlation(points.x[i] - points.x[j],
                                                                points.y[i] - points.y[j],
                                                                points.z[i] - points.z[j]);
        }
    }
    bool stored() const { return stored_.size() > 0; }
    int Apply(const Epetra_MultiVector& X, Epetra_MultiVector& Y) const override {
        const int n = static_cast<int>(points_.size());
        const int nv = X.NumVectors();
        double* xp = nullptr;
        double* yp = nullptr;
        int ldx = 0, ldy = 0;
        X.ExtractView(&xp, &ldx);
        Y.ExtractView(&yp, &ldy);
        using Stride = Eigen::OuterStride<>;
        Eigen::Map<const Eigen::MatrixXd, 0, Stride> x(xp, n, nv, Stride(ldx));
        Eigen::Map<Eigen::MatrixXd, 0, Stride> y(yp, n, nv, Stride(ldy));
        ++applies_;
        if (stored()) {
            y.noalias() = stored_ * x;
            return 0;
        }
        Eigen::MatrixXd panel(kPanel, n);
        for (int i0 = 0; i0 < n; i0 += kPanel) {
            const int rows = std::min(kPanel, n - i0);
            for (int j = 0; j < n; ++j)
                for (int r = 0; r < rows; ++r) {
                    const int i = i0 + r;
                    panel(r, j) = i == j ? 1.0
                                         : kernel_.correlation(points_.x[i] - points_.x[j],
                                                               points_.y[i] - points_.y[j],
                                                               points_.z[i] - points_.z[j]);
                }
            y.middleRows(i0, rows).noalias() = panel.topRows(rows) * x;
        }
        return 0;
    }
    int SetUseTranspose(bool) override { return 0; }  // symmetric
    int ApplyInverse(const Epetra_MultiVector&, Epetra_MultiVector&) const override { return -1; }
    double NormInf() const override { return 0; }
    const char* Label() const override { return "rftdem correlation operator"; }
    bool UseTranspose() const override { return false; }
    bool HasNormInf() const override { return false; }
    const Epetra_Comm& Comm() const override { return map_.Comm(); }
    const Epetra_Map& OperatorDomainMap() const override { return map_; }
    const Epetra_Map& OperatorRangeMap() const override { return map_; }
    long applies() const { return applies_; }

  private:
    static constexpr int kPanel = 128;
    static constexpr std::size_t kStoreBytes = std::size_t{1} << 30;
    Eigen::MatrixXd stored_;
    const PointSet& points_;
    const Kernel& kernel_;
    const Epetra_Map& map_;
    mutable long applies_ = 0;
};

struct Eigenpairs {
    Eigen::VectorXd values;   // descending
    Eigen::MatrixXd vectors;  // n x nev, orthonormal
    long applies = 0;
    bool stored = false;
    bool dense = false;
};

// nev close to n: a Krylov method has no room; the dense eigensolver is the right tool
// (only reached for small n, where rho fits in memory).
Eigenpairs solve_dense(const PointSet& points, const Kernel& kernel, int nev) {
    const auto c = correlation_matrix(points, kernel);
    const auto n = static_cast<Eigen::Index>(points.size());
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(
        Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
            c.data(), n, n));
    if (eig.info() != Eigen::Success) throw std::runtime_error("kl: dense eigensolver failed");
    Eigenpairs out;
    out.values = eig.eigenvalues().reverse().head(nev);
    out.vectors = eig.eigenvectors().rowwise().reverse().leftCols(nev);
    out.stored = true;
    out.dense = true;
    return out;
}

Eigenpairs solve_largest(const PointSet& points, const Kernel& kernel, int nev) {
    const int n_points = static_cast<int>(points.size());
    if (3 * nev + 16 > n_points) {
        if (points.size() > 8000)
            throw std::runtime_error(
                "kl: " + std::to_string(nev) + " modes of " + std::to_string(n_points) +
                " points is beyond a Krylov eigensolver and too large for a dense one");
        return solve_dense(points, kernel, nev);
    }
    using MV = Epetra_MultiVector;
    using OP = Epetra_Operator;
    const int n = static_cast<int>(points.size());
    // Serial communicator: works with or without MPI_Init, in a plain process or one rank.
    Epetra_SerialComm comm;
    Epetra_Map map(n, 0, comm);
    auto op = Teuchos::rcp(new CorrelationOperator(points, kernel, map));
    const int block = std::min(8, std::max(1, n / 4));
    auto start = Teuchos::rcp(new MV(map, block));
    // A deterministic start block (Random() would depend on Epetra's global seed state).
    for (int v = 0; v < block; ++v)
        for (int i = 0; i < n; ++i)
            (*start)[v][i] = std::sin(1.0 + 0.7 * i + 1.3 * v * (i % 17)) + 0.1 * (v + 1);
    auto problem = Teuchos::rcp(new Anasazi::BasicEigenproblem<double, MV, OP>(op, start));
    problem->setHermitian(true);
    problem->setNEV(nev);
    if (!problem->setProblem()) throw std::runtime_error("kl: Anasazi rejected the eigenproblem");
    Teuchos::ParameterList pl;
    // Largest algebraic: rho is PSD for a valid kernel, and for an indefinite one (the
    // isotropic triangular in 3-D) the negative eigenvalues must not be taken.
    pl.set("Which", std::string("LR"));  // largest real part
    pl.set("Block Size", block);
    const int num_blocks =
        std::min(std::max(3 * ((nev + block - 1) / block), 6), std::max(2, (n - 1) / block));
    pl.set("Num Blocks", num_blocks);
    // A flat spectrum (small SOF) converges slowly; give up after 100 restarts and say so.
    pl.set("Maximum Restarts", 100);
    pl.set("Convergence Tolerance", 1e-9);
    pl.set("Verbosity", static_cast<int>(Anasazi::Errors));
    // DGKS re-orthogonalises and refills rank-deficient blocks; SVQB gives up ("constraints
    // not feasible") once the Krylov space reaches the numerical null space of a smooth
    // kernel's rho, which is common at large SOF.
    pl.set("Orthogonalization", std::string("DGKS"));
    Anasazi::BlockKrylovSchurSolMgr<double, MV, OP> solver(problem, pl);
    const Anasazi::ReturnType status = solver.solve();
    const Anasazi::Eigensolution<double, MV>& solution = problem->getSolution();
    if (status != Anasazi::Converged || solution.numVecs < nev)
        throw std::runtime_error("kl: Anasazi Block Krylov-Schur converged " +
                                 std::to_string(solution.numVecs) + " of " + std::to_string(nev) +
                                 " eigenpairs");
    // Sort by eigenvalue, descending (Anasazi returns LM order, but be explicit).
    std::vector<int> order(solution.numVecs);
    std::iota(order.begin(), order.end(), 0);
    std::sort(order.begin(), order.end(), [&](int a, int b) {
        return solution.Evals[a].realpart > solution.Evals[b].realpart;
    });
    Eigenpairs out;
    out.values.resize(nev);
    out.vectors.resize(n, nev);
    for (int k = 0; k < nev; ++k) {
        const int s = order[k];
        out.values[k] = solution.Evals[s].realpart;
        for (int i = 0; i < n; ++i) out.vectors(i, k) = (*solution.Evecs)[s][i];
    }
    out.applies = op->applies();
    out.stored = op->stored();
    return out;
}

class AnasaziKL final : public SamplerMethod {
  public:
    AnasaziKL(const PointSet& points, const Kernel& kernel, const SamplerSettings& settings)
        : SamplerMethod(points.size()) {
        const auto start = std::chrono::steady_clock::now();
        const int n = static_cast<int>(points.size());
        if (n < 8) throw std::invalid_argument("kl: needs at least 8 points");
        // Beyond a few hundred modes Krylov-Schur on n points is no longer cheap, and a KL
        // that needs them does not compress: stop and say so.
        const int max_modes = std::max(1, std::min(n / 2, 512));
        int nev = settings.kl_modes > 0 ? std::min(settings.kl_modes, n) : std::min(16, max_modes);
        Eigenpairs pairs;
        Eigen::VectorXd variance;
        long applies = 0;
        bool stored = false, dense = false;
        for (;;) {
            pairs = solve_largest(points, kernel, nev);
            applies += pairs.applies;
            stored = pairs.stored;
            dense = pairs.dense;
            // Keep the fewest modes meeting both targets (the trace of rho is n).
            variance = Eigen::VectorXd::Zero(n);
            int keep = 0;
            bool met = false;
            for (int k = 0; k < nev; ++k) {
                const double lambda = std::max(pairs.values[k], 0.0);
                variance.array() += lambda * pairs.vectors.col(k).array().square();
                keep = k + 1;
                if (settings.kl_modes > 0) continue;
                const double mean_error = 1.0 - variance.mean();
                const double worst_error = (1.0 - variance.array()).abs().maxCoeff();
                if (mean_error <= settings.variance_error &&
                    (settings.normalize_variance ||
                     worst_error <= settings.pointwise_variance_error)) {
                    met = true;
                    break;
                }
            }
            if (settings.kl_modes > 0 || met) {
                modes_ = keep;
                break;
            }
            if (nev >= max_modes)
                throw std::runtime_error(
                    "kl: " + std::to_string(nev) + " modes (the cap, for n = " + std::to_string(n) +
                    ") do not meet the variance error target: the KL does not compress at this "
                    "SOF; use cholesky or vecchia");
            // Every further mode holds at most the smallest eigenvalue found, so the mean
            // target needs at least nev + (remaining trace) / lambda_min modes: a flat spectrum
            // (small SOF) is detected after one solve instead of several.
            if (pairs.values[nev - 1] <= 0)
                throw std::runtime_error(
                    "kl: the positive spectrum is exhausted after " + std::to_string(nev) +
                    " modes and the targets are still missed (kernel '" + kernel.spec().name +
                    "' is not positive definite on these points)");
            const double lambda_min = pairs.values[nev - 1];
            const double remaining =
                (1.0 - settings.variance_error) * n - pairs.values.head(nev).cwiseMax(0.0).sum();
            const double lower_bound = nev + std::max(0.0, remaining) / lambda_min;
            if (!(lower_bound <= max_modes))
                throw std::runtime_error(
                    "kl: at least " +
                    std::to_string(static_cast<long>(std::ceil(std::min(lower_bound, 1e15)))) +
                    " modes needed (cap " + std::to_string(max_modes) +
                    " for n = " + std::to_string(n) +
                    "): the KL does not compress at this SOF; use cholesky or vecchia");
            nev = std::min(std::max(2 * nev, static_cast<int>(std::ceil(1.2 * lower_bound))),
                           max_modes);
        }
        basis_ = pairs.vectors.leftCols(modes_) *
                 pairs.values.head(modes_).cwiseMax(0.0).cwiseSqrt().asDiagonal();
        const double trace_fraction = pairs.values.head(modes_).cwiseMax(0.0).sum() / n;
        if (settings.normalize_variance) {
            for (int i = 0; i < n; ++i) basis_.row(i) /= basis_.row(i).norm();
        }
        report_.method = "kl";
        report_.modes = modes_;
        report_.captured_variance = trace_fraction;
        char buf[256];
        const std::string solver =
            dense ? std::string("Eigen dense eigensolver (modes close to n, no room for Krylov)")
                  : "Anasazi Block Krylov-Schur on the correlation operator (" +
                        std::string(stored ? "rho stored" : "matrix-free") + ", " +
                        std::to_string(applies) + " block applies)";
        std::snprintf(buf, sizeof buf, "%s; %d modes capture %.4f of the variance%s",
                      solver.c_str(), modes_, trace_fraction,
                      settings.normalize_variance ? "; each point rescaled to unit variance" : "");
        report_.reason = buf;
        report_.memory_bytes = static_cast<std::size_t>(basis_.size()) * sizeof(double);
        report_.setup_seconds = seconds_since(start);
    }
    std::size_t latent_size() const override { return static_cast<std::size_t>(modes_); }
    void apply(std::span<const double> latent, std::span<double> out) const override {
        Eigen::Map<const Eigen::VectorXd> u(latent.data(), latent.size());
        Eigen::Map<Eigen::VectorXd> x(out.data(), out.size());
        x.noalias() = basis_ * u;
    }
    Eigen::MatrixXd covariance_columns(std::span<const std::size_t> columns) const override {
        Eigen::MatrixXd rows(modes_, columns.size());
        for (std::size_t c = 0; c < columns.size(); ++c)
            rows.col(c) = basis_.row(columns[c]).transpose();
        return basis_ * rows;
    }
    bool variances(std::span<double> out) const override {
        for (std::size_t i = 0; i < size(); ++i) out[i] = basis_.row(i).squaredNorm();
        return true;
    }

  private:
    int modes_ = 0;
    Eigen::MatrixXd basis_;  // n x modes: phi_k sqrt(lambda_k)
};

std::unique_ptr<SamplerMethod> make_kl_anasazi(const PointSet& points, const Kernel& kernel,
                                               const SamplerSettings& settings) {
    return std::make_unique<AnasaziKL>(points, kernel, settings);
}

}  // namespace

MethodEntry kl_anasazi_method() {
    // Discrete KL costs O(n^2) per operator apply: worth trying only on small sets.
    return {"kl", &make_kl_anasazi, [](const PointSet& points, const Kernel&) {
                return points.size() <= 6000 ? std::vector<AutoCandidate>{{4, "kl"}}
                                             : std::vector<AutoCandidate>{};
            }};
}

}  // namespace rftdem::field::detail
