#include "calibration/monte_carlo.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cstring>

namespace rftdem::calibration {

std::uint64_t stable_hash(const std::string& text) {
    // FNV-1a, 64 bit: the same value on every platform and standard library, so a resumed
    // calibration finds the evaluation files of an interrupted one whatever built it.
    std::uint64_t h = 0xcbf29ce484222325ULL;
    for (unsigned char ch : text) {
        h ^= ch;
        h *= 0x100000001b3ULL;
    }
    return h;
}

Simulator monte_carlo_simulator(const uq::RunOptions& options, const std::filesystem::path& work_dir) {
    return [options, work_dir](const uq::Study& input, int) {
        uq::RunOptions run = options;
        // The calibration settings do not change a run: an evaluation is stored with the
        // default ones, so a calibration whose stages or tolerance were edited still finds the
        // evaluations it shares with an earlier one.
        uq::Study study = input;
        study.calibration = uq::CalibrationSection{};
        const std::string text = uq::to_toml(study);
        run.output = work_dir / fmt::format("eval-{:016x}.h5", stable_hash(text));
        const auto start = std::chrono::steady_clock::now();
        const uq::StudyOutcome outcome = uq::run_study(study, run);
        Statistics s;
        if (!outcome.summaries.empty()) {
            const auto& v = outcome.summaries.front();
            s.characteristic_strength_mpa = v.lsq.characteristic_strength;
            s.weibull_modulus = v.lsq.weibull_modulus;
            s.strength_interval = v.intervals.lsq_characteristic_strength;
            s.modulus_interval = v.intervals.lsq_weibull_modulus;
            s.mle_weibull_modulus = v.mle.weibull_modulus;
            s.mle_characteristic_strength_mpa = v.mle.characteristic_strength;
            s.realizations = v.realizations;
        }
        // The evaluation's cost: the wall time of every run that worked on its file, so a
        // replayed evaluation reports what it cost when it ran, not the 0 s of reading it.
        s.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
        for (const auto& m : outcome.metrics)
            if (m.name == "run.total_wall_seconds") s.seconds = std::max(s.seconds, m.value);
        if (options.transport && options.transport->size() > 1) {
            static_assert(std::is_trivially_copyable_v<Statistics>);
            std::vector<char> bytes(sizeof(Statistics));
            std::memcpy(bytes.data(), &s, sizeof(Statistics));
            options.transport->broadcast(bytes);
            std::memcpy(&s, bytes.data(), sizeof(Statistics));
        }
        return s;
    };
}

}  // namespace rftdem::calibration
