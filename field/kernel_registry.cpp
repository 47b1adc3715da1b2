// The list of kernels: adding one is its file (defining make_<name>_kernel) plus one line
// here (LAMMPS style).
#include "field/kernel.hpp"

#include <functional>
#include <stdexcept>
#include <utility>

namespace rftdem::field {

// clang-format off
#define RFTDEM_KERNELS(X)    \
    X(gaussian)              \
    X(exponential)           \
    X(triangular)            \
    X(triangular_separable)  \
    /* a new kernel: one line X(<name>) above */
// clang-format on

#define RFTDEM_DECLARE_KERNEL(name) std::unique_ptr<Kernel> make_##name##_kernel(const KernelSpec&);
RFTDEM_KERNELS(RFTDEM_DECLARE_KERNEL)
#undef RFTDEM_DECLARE_KERNEL

namespace {
using Factory = std::unique_ptr<Kernel> (*)(const KernelSpec&);
#define RFTDEM_KERNEL_ENTRY(name) {#name, make_##name##_kernel},
const std::pair<const char*, Factory> kKernels[] = {RFTDEM_KERNELS(RFTDEM_KERNEL_ENTRY)};
#undef RFTDEM_KERNEL_ENTRY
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
