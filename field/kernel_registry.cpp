// The list of kernels: adding one is a new file plus one line here (LAMMPS style).
#include "field/kernel.hpp"

#include <functional>
#include <stdexcept>
#include <utility>

namespace rftdem::field {

std::unique_ptr<Kernel> make_gaussian_kernel(const KernelSpec&);
std::unique_ptr<Kernel> make_exponential_kernel(const KernelSpec&);
std::unique_ptr<Kernel> make_triangular_kernel(const KernelSpec&);
std::unique_ptr<Kernel> make_triangular_separable_kernel(const KernelSpec&);

namespace {
using Factory = std::unique_ptr<Kernel> (*)(const KernelSpec&);
const std::pair<const char*, Factory> kKernels[] = {
    {"gaussian", make_gaussian_kernel},
    {"exponential", make_exponential_kernel},
    {"triangular", make_triangular_kernel},
    {"triangular_separable", make_triangular_separable_kernel},
};
}  // namespace

std::vector<std::string> kernel_names() {
    std::vector<std::string> names;
    for (const auto& [name, factory] : kKernels) names.emplace_back(name);
    return names;
}

std::unique_ptr<Kernel> make_kernel(const KernelSpec& spec) {
    for (const auto& [name, factory] : kKernels) {
        if (spec.name == name) return factory(spec);
    }
    std::string known;
    for (const auto& [name, factory] : kKernels)
        known += (known.empty() ? "" : ", ") + std::string(name);
    throw std::invalid_argument("unknown correlation kernel '" + spec.name + "' (known: " + known +
                                ")");
}

}  // namespace rftdem::field
