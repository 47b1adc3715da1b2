#include "calibration/monte_carlo.hpp"
#include "uq/store/metrics.hpp"

#include <fmt/format.h>

#include "uq/store/results_store.hpp"

#include <algorithm>
#include <chrono>
#include <cstring>
#include <filesystem>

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

Simulator monte_carlo_simulator(const uq::RunOptions& options,
                                const std::filesystem::path& work_dir) {
    return [options, work_dir](const uq::Study& input, int) {
        uq::RunOptions run = options;
        // The calibration settings do not change a run: an evaluation is stored with the
        // default ones, so a calibration whose stages or tolerance were edited still finds the
        // evaluations it shares with an earlier one.
        uq::Study study = input;
        clear_section(study);
        // The file of an evaluation is named by its study without the number of realizations
        // and by that number: a larger evaluation of the same point (the next stage starting
        // where the last one ended) starts from a copy of the largest smaller one and runs
        // only the realizations beyond it (realization k is the same crush whatever N is).
        const int n = static_cast<int>(study.monte_carlo.realizations);
        uq::Study unsized = study;
        unsized.monte_carlo.realizations = 1;
        const std::string stem = fmt::format("eval-{:016x}", stable_hash(uq::to_toml(unsized)));
        run.output = work_dir / fmt::format("{}-n{}.h5", stem, n);
        Statistics s;
        double earlier_seconds = 0;
        const bool root = !options.transport || options.transport->rank() == 0;
        std::error_code ec;
        if (root && !std::filesystem::exists(run.output, ec)) {
            int best = 0;
            for (int m = n - 1; m >= 1 && best == 0; --m)
                if (std::filesystem::is_regular_file(work_dir / fmt::format("{}-n{}.h5", stem, m),
                                                     ec))
                    best = m;
            if (best > 0) {
                const auto from = work_dir / fmt::format("{}-n{}.h5", stem, best);
                try {
                    const auto file = uq::ResultsStore::read(from);
                    if (static_cast<int>(file.records.size()) == best) {  // a finished evaluation
                        earlier_seconds =
                            uq::value_of(file.study_metrics, uq::metric::run_total_wall_seconds, 0);
                        std::filesystem::copy_file(from, run.output);
                        s.extended_from = best;
                    }
                } catch (const std::exception&) {
                    // unreadable: run this evaluation from scratch
                }
            }
        }
        const auto start = std::chrono::steady_clock::now();
        const uq::StudyOutcome outcome = uq::run_study(study, run);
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
        // The evaluation's cost: the wall time of every run that worked on its file, less that
        // of the evaluation it extended; so a replayed evaluation reports what it cost when it
        // ran, not the 0 s of reading it.
        s.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
        if (const double total = uq::value_of(outcome.metrics, uq::metric::run_total_wall_seconds);
            std::isfinite(total))
            s.seconds = std::max(s.seconds, total - earlier_seconds);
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
