// Gaussian kernel, docs/model.md 4: rho = exp(-pi [(dx/dx_sof)^2 + (dy/dy_sof)^2 + (dz/dz_sof)^2]).
#include "field/kernel.hpp"

#include <cmath>
#include <numbers>

namespace rftdem::field {
namespace {
class GaussianKernel final : public Kernel {
  public:
    explicit GaussianKernel(const KernelSpec& spec) : Kernel(spec) {
        for (int a = 0; a < 3; ++a)
            coefficient_[a] = std::numbers::pi / (spec.sof_m[a] * spec.sof_m[a]);
    }
    double correlation(double dx, double dy, double dz) const override {
        return std::exp(
            -(coefficient_[0] * dx * dx + coefficient_[1] * dy * dy + coefficient_[2] * dz * dz));
    }
    // exp(-pi r^2 / sof^2) < eps  <=>  r > sof sqrt(ln(1/eps) / pi)
    double support_radius_m(double eps) const override {
        return max_sof_m() * std::sqrt(std::log(1.0 / eps) / std::numbers::pi);
    }
    bool separable() const override { return true; }
    double correlation_1d(int axis, double d) const override {
        return std::exp(-coefficient_[axis] * d * d);
    }

  private:
    double coefficient_[3];
};
}  // namespace

std::unique_ptr<Kernel> make_gaussian_kernel(const KernelSpec& spec) {
    return std::make_unique<GaussianKernel>(spec);
}

}  // namespace rftdem::field
