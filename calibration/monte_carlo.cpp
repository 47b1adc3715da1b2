#include "calibration/monte_carlo.hpp"

#include <fmt/format.h>

#include <cmath>
#include <cstring>
#include <functional>
#include <limits>

namespace rftdem::calibration {

Simulator monte_carlo_simulator(const uq::RunOptions& options, const std::filesystem::path& work_dir) {
    return [options, work_dir](const uq::Study& study, int) {
        uq::RunOptions run = options;
        const std::string text = uq::to_toml(study);
        run.output = work_dir / fmt::format("eval-{:016x}.h5", std::hash<std::string>{}(text));
        const uq::StudyOutcome outcome = uq::run_study(study, run);
        Statistics s{std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::quiet_NaN()};
        if (!outcome.summaries.empty()) {
            s.characteristic_strength_mpa = outcome.summaries.front().lsq.characteristic_strength;
            s.weibull_modulus = outcome.summaries.front().lsq.weibull_modulus;
        }
        if (options.transport && options.transport->size() > 1) {
            std::vector<char> bytes(sizeof(Statistics));
            std::memcpy(bytes.data(), &s, sizeof(Statistics));
            options.transport->broadcast(bytes);
            std::memcpy(&s, bytes.data(), sizeof(Statistics));
        }
        return s;
    };
}

}  // namespace rftdem::calibration
