// The list of sampling methods: adding one is its file (a SamplerMethod and its
// `<file>_method()` entry) plus one line here.
#include "field/sampler_method.hpp"

#include <stdexcept>

namespace rftdem::field::detail {

// clang-format off
#define RFTDEM_FIELD_METHODS(X) \
    X(cholesky)                 \
    X(kl_anasazi)               \
    X(kl_tensor)                \
    X(vecchia)                  \
    /* a new method: one line X(<file>) above */
// clang-format on

#define RFTDEM_DECLARE_METHOD(file) MethodEntry file##_method();
RFTDEM_FIELD_METHODS(RFTDEM_DECLARE_METHOD)
#undef RFTDEM_DECLARE_METHOD

const std::vector<MethodEntry>& methods() {
#define RFTDEM_METHOD_ENTRY(file) file##_method(),
    static const std::vector<MethodEntry> table{RFTDEM_FIELD_METHODS(RFTDEM_METHOD_ENTRY)};
#undef RFTDEM_METHOD_ENTRY
    return table;
}

std::unique_ptr<SamplerMethod> make_method(const std::string& name, const PointSet& points,
                                           const Kernel& kernel, const SamplerSettings& settings) {
    for (const auto& m : methods())
        if (name == m.name) return m.make(points, kernel, settings);
    std::string known = "auto";
    for (const auto& m : methods()) known += std::string(", ") + m.name;
    throw std::invalid_argument("unknown field method '" + name + "' (known: " + known + ")");
}

}  // namespace rftdem::field::detail
