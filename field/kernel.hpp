#pragma once
// Correlation kernels (docs/model.md 4). One file per kernel, registered by one line in
// kernel_registry.cpp.
#include <array>
#include <memory>
#include <string>
#include <vector>

namespace rftdem::field {

struct KernelSpec {
    std::string name = "gaussian";
    // Scale of fluctuation per axis, metres; equal values = isotropic.
    std::array<double, 3> sof_m{1e-3, 1e-3, 1e-3};
};

class Kernel {
  public:
    explicit Kernel(const KernelSpec& spec);
    virtual ~Kernel() = default;
    const KernelSpec& spec() const { return spec_; }
    // rho for a separation (dx, dy, dz) in metres; rho(0) = 1.
    virtual double correlation(double dx, double dy, double dz) const = 0;
    // Distance (m) beyond which |rho| < eps in every direction: the cut-off for sparsity.
    virtual double support_radius_m(double eps) const = 0;
    // A separable kernel is rho = f_x(dx) f_y(dy) f_z(dz); its 1-D factors let the
    // Karhunen-Loeve expansion on a box be built from 1-D eigenproblems (kl_tensor).
    virtual bool separable() const { return false; }
    virtual double correlation_1d(int axis, double d) const;
    double max_sof_m() const;
    double min_sof_m() const;

  private:
    KernelSpec spec_;
};

// Throws std::invalid_argument naming the unknown kernel and listing the known ones, or
// naming a non-positive / non-finite SOF.
std::unique_ptr<Kernel> make_kernel(const KernelSpec& spec);
std::vector<std::string> kernel_names();

// Isotropic spec helper.
KernelSpec isotropic(std::string name, double sof_m);

}  // namespace rftdem::field
