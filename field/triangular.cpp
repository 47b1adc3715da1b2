// Triangular kernel, docs/model.md 4: rho = max(0, 1 - |d| / sof), |d| the SOF-scaled
// Euclidean distance. Caution: this isotropic tent is a valid correlation only in 1-D;
// in 3-D its correlation matrix can be indefinite, so Cholesky reports the jitter (or
// eigenvalue clipping) it needed and the covariance error that follows.
#include "field/kernel.hpp"

#include <algorithm>
#include <cmath>

namespace rftdem::field {
namespace {
class TriangularKernel final : public Kernel {
  public:
    explicit TriangularKernel(const KernelSpec& spec) : Kernel(spec) {
        for (int a = 0; a < 3; ++a) inverse_sof_[a] = 1.0 / spec.sof_m[a];
    }
    double correlation(double dx, double dy, double dz) const override {
        const double ux = dx * inverse_sof_[0], uy = dy * inverse_sof_[1],
                     uz = dz * inverse_sof_[2];
        return std::max(0.0, 1.0 - std::sqrt(ux * ux + uy * uy + uz * uz));
    }
    // Compact support: rho = 0 beyond one SOF whatever eps.
    double support_radius_m(double) const override { return max_sof_m(); }

  private:
    double inverse_sof_[3];
};
}  // namespace

std::unique_ptr<Kernel> make_triangular_kernel(const KernelSpec& spec) {
    return std::make_unique<TriangularKernel>(spec);
}

}  // namespace rftdem::field
