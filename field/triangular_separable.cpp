// Separable triangular kernel: rho = prod_a max(0, 1 - |d_a| / sof_a). Unlike the
// isotropic tent (triangular.cpp) it is positive definite in 3-D (a product of 1-D
// correlations), so every method applies; its 1-D factors also suit kl_tensor.
#include "field/kernel.hpp"

#include <algorithm>
#include <cmath>

namespace rftdem::field {
namespace {
class SeparableTriangularKernel final : public Kernel {
  public:
    explicit SeparableTriangularKernel(const KernelSpec& spec) : Kernel(spec) {
        for (int a = 0; a < 3; ++a) inverse_sof_[a] = 1.0 / spec.sof_m[a];
    }
    double correlation(double dx, double dy, double dz) const override {
        return correlation_1d(0, dx) * correlation_1d(1, dy) * correlation_1d(2, dz);
    }
    // Zero once any axis separation exceeds its SOF: within the box of half-widths sof_a,
    // hence within the sphere of radius |sof|.
    double support_radius_m(double) const override {
        const auto& s = spec().sof_m;
        return std::sqrt(s[0] * s[0] + s[1] * s[1] + s[2] * s[2]);
    }
    bool separable() const override { return true; }
    double correlation_1d(int axis, double d) const override {
        return std::max(0.0, 1.0 - std::abs(d) * inverse_sof_[axis]);
    }

  private:
    double inverse_sof_[3];
};
}  // namespace

std::unique_ptr<Kernel> make_triangular_separable_kernel(const KernelSpec& spec) {
    return std::make_unique<SeparableTriangularKernel>(spec);
}

}  // namespace rftdem::field
