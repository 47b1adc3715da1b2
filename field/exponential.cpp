// Exponential (Markov) kernel, docs/model.md 4: rho = exp(-2 |d| / sof), with |d| the
// SOF-scaled Euclidean distance sqrt((dx/sx)^2 + (dy/sy)^2 + (dz/sz)^2).
#include "field/kernel.hpp"

#include <cmath>

namespace rftdem::field {
namespace {
class ExponentialKernel final : public Kernel {
  public:
    explicit ExponentialKernel(const KernelSpec& spec) : Kernel(spec) {
        for (int a = 0; a < 3; ++a) inverse_sof_[a] = 1.0 / spec.sof_m[a];
    }
    double correlation(double dx, double dy, double dz) const override {
        const double ux = dx * inverse_sof_[0], uy = dy * inverse_sof_[1],
                     uz = dz * inverse_sof_[2];
        return std::exp(-2.0 * std::sqrt(ux * ux + uy * uy + uz * uz));
    }
    // exp(-2 r / sof) < eps  <=>  r > sof ln(1/eps) / 2
    double support_radius_m(double eps) const override {
        return max_sof_m() * 0.5 * std::log(1.0 / eps);
    }

  private:
    double inverse_sof_[3];
};
}  // namespace

std::unique_ptr<Kernel> make_exponential_kernel(const KernelSpec& spec) {
    return std::make_unique<ExponentialKernel>(spec);
}

}  // namespace rftdem::field
