#include "field/kernel.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace rftdem::field {

Kernel::Kernel(const KernelSpec& spec) : spec_(spec) {
    for (int a = 0; a < 3; ++a) {
        const double sof = spec.sof_m[a];
        if (!(std::isfinite(sof) && sof > 0)) {
            throw std::invalid_argument("kernel '" + spec.name + "': sof_m[" + std::to_string(a) +
                                        "] = " + std::to_string(sof) +
                                        " must be positive and finite");
        }
    }
}

double Kernel::correlation_1d(int, double) const {
    throw std::logic_error("kernel '" + spec_.name + "' is not separable");
}

double Kernel::max_sof_m() const {
    return *std::max_element(spec_.sof_m.begin(), spec_.sof_m.end());
}
double Kernel::min_sof_m() const {
    return *std::min_element(spec_.sof_m.begin(), spec_.sof_m.end());
}

KernelSpec isotropic(std::string name, double sof_m) {
    KernelSpec spec;
    spec.name = std::move(name);
    spec.sof_m = {sof_m, sof_m, sof_m};
    return spec;
}

}  // namespace rftdem::field
