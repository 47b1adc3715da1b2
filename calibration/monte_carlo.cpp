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
    namespace fs = std::filesystem;
    // The name comes from the keys that differ from their defaults, so that keys rftdem adds
    // later at their defaults leave it alone. Files of this point may also carry the stem and
    // a second hash (made when a default had changed, below) or the hash of the full study text
    // alone (how earlier versions named them).
    const std::string stem =
        fmt::format("eval-{:016x}", stable_hash(uq::changed_keys_toml(unsized)));
    const std::string full = fmt::format("{:016x}", stable_hash(uq::to_toml(unsized)));
    auto name = [](const std::string& st, int m) { return fmt::format("{}-n{}.h5", st, m); };
    std::string chosen = name(stem, n);
    if (!transport || transport->rank() == 0) {
        std::error_code ec;
        // the files that may hold this point's crushes, by their realization count
        std::vector<std::pair<int, fs::path>> candidates;
        for (const auto& entry : fs::directory_iterator(work_dir, ec)) {
            const std::string f = entry.path().filename().string();
            const auto dash = f.rfind("-n");
            if (dash == std::string::npos || f.size() < dash + 6 || f.substr(f.size() - 3) != ".h5")
                continue;
            const std::string prefix = f.substr(0, dash),
                              count = f.substr(dash + 2, f.size() - dash - 5);
            if (count.empty() || count.find_first_not_of("0123456789") != std::string::npos ||
                count.size() > 7)
                continue;
            if (prefix == stem || prefix.rfind(stem + "-", 0) == 0 || prefix == "eval-" + full)
                candidates.emplace_back(std::stoi(count), entry.path());
        }
        auto same = [&](const fs::path& p, int& records, double& seconds) {
            const std::string text = stored_study(p, records, seconds);
            return !text.empty() && uq::describes_same_runs(text, study);
        };
        int records = 0;
        double seconds = 0;
        // A file under the chosen name that holds other runs (made before a default changed)
        // is left as it is: this evaluation goes under a second name, one found earlier if any.
        if (fs::exists(work_dir / chosen, ec) && !same(work_dir / chosen, records, seconds)) {
            chosen = name(stem + "-" + full, n);
            for (const auto& [m, p] : candidates)
                if (m == n && p.filename().string().rfind(stem + "-", 0) == 0 &&
                    same(p, records, seconds)) {
                    chosen = p.filename().string();
                    break;
                }
        }
        const fs::path target = work_dir / chosen;
        // Otherwise the best file of this point under another name starts it: one of the same
        // count (a replay, or an interrupted evaluation to resume), else the largest finished
        // smaller one (extended). Copied under a temporary name and renamed, so that a kill
        // leaves no partial file under the real one; a copy that fails starts from scratch.
        if (!fs::exists(target, ec)) {
            std::sort(candidates.begin(), candidates.end(),
                      [](const auto& x, const auto& y) { return x.first > y.first; });
            for (const auto& [m, from] : candidates) {
                if (m > n || from == target || !same(from, records, seconds)) continue;
                if (m < n && records != m) continue;  // an unfinished smaller evaluation
                const fs::path part = fs::path(target).concat(".part");
                try {
                    fs::copy_file(from, part, fs::copy_options::overwrite_existing);
                    fs::rename(part, target);
                } catch (const fs::filesystem_error&) {
                    fs::remove(part, ec);
                    break;
                }
                if (m < n) {
                    extended_from = m;
                    earlier_seconds = seconds;
                }
                break;
            }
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
