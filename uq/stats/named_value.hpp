#pragma once
// A named number, the currency of summaries and the results file's /summary: a sweep coordinate
// ("field.cov" = 0.3) or a metric ("field.mean_variance_error"; uq/store/metrics.hpp lists
// them).
#include <string>

namespace rftdem::uq {

// A named number: a sweep coordinate ("field.cov" = 0.3) or a metric ("kl.variance_error").
struct NamedValue {
    std::string name;
    double value = 0;
};

}  // namespace rftdem::uq
