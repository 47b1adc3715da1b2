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

namespace {

// The study text stored in a results file; empty if the file cannot be read.
std::string stored_study(const std::filesystem::path& path, int& records, double& wall_seconds) {
    try {
        const auto file = uq::ResultsStore::read(path);
        records = static_cast<int>(file.records.size());
        wall_seconds = uq::value_of(file.study_metrics, uq::metric::run_total_wall_seconds, 0);
        return file.study_text;
    } catch (const std::exception&) {
        return {};
    }
}

}  // namespace

std::string evaluation_file(const std::filesystem::path& work_dir, const uq::Study& study,
                            const uq::Study& unsized, int n, int& extended_from,
                            double& earlier_seconds, uq::Transport* transport) {
    // The name comes from the keys that differ from their defaults, so that keys rftdem adds
    // later at their defaults leave it alone. Two other names are looked for as well: the hash
    // of the full study text (how earlier versions named them), and the one below that keeps a
    // file of other runs from being overwritten after a default changed.
    const std::string stem =
        fmt::format("eval-{:016x}", stable_hash(uq::changed_keys_toml(unsized)));
    const std::string full = fmt::format("{:016x}", stable_hash(uq::to_toml(unsized)));
    const std::string stems[] = {stem, stem + "-" + full, "eval-" + full};
    auto name = [](const std::string& st, int m) { return fmt::format("{}-n{}.h5", st, m); };
    std::string chosen = name(stem, n);
    if (!transport || transport->rank() == 0) {
        std::error_code ec;
        int records = 0;
        double seconds = 0;
        // A file under the chosen name that holds other runs (made before a default changed)
        // is left as it is; this evaluation goes under the name with the full text's hash.
        if (std::filesystem::exists(work_dir / chosen, ec) &&
            !uq::describes_same_runs(stored_study(work_dir / chosen, records, seconds), study))
            chosen = name(stems[1], n);
        const auto target = work_dir / chosen;
        // Otherwise the largest finished evaluation of this point under any of its names
        // starts it: the same one under another name is a replay, a smaller one is extended.
        bool found = std::filesystem::exists(target, ec);
        for (int m = n; m >= 1 && !found; --m)
            for (const auto& st : stems) {
                const auto from = work_dir / name(st, m);
                if (from == target || !std::filesystem::is_regular_file(from, ec)) continue;
                const std::string text = stored_study(from, records, seconds);
                if (records != m || !uq::describes_same_runs(text, study)) continue;
                std::filesystem::copy_file(from, target);
                if (m < n) {
                    extended_from = m;
                    earlier_seconds = seconds;
                }
                found = true;
                break;
            }
    }
    if (transport && transport->size() > 1) {
        std::vector<char> bytes(chosen.begin(), chosen.end());
        transport->broadcast(bytes);
        chosen.assign(bytes.begin(), bytes.end());
    }
    return chosen;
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
        Statistics s;
        double earlier_seconds = 0;
        run.output = work_dir / evaluation_file(work_dir, study, unsized, n, s.extended_from,
                                                earlier_seconds, options.transport);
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
