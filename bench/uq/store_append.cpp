// The results store's append cost against the number of records already in the file.
// Each record is what a campaign crush stores: a 200-point curve and 300 bond breaks (the
// 1.18 mm particle breaks 10-17 % of its ~9,000 bonds; output.breaks keeps every one).
//
//   build/bench/uq/store_append [records [report_every [batch]]]   (default 10000 1000 1)
//
// Prints, per block of report_every records, the mean time per record and the worst time of
// one append (write and fsync: what the coordinator pays per commit), the file size, and the
// total. batch > 1 stores that many records per append, as a coordinator does with what has
// arrived while it synced: the per-record cost then shows what its throughput can reach.
#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "uq/store/results_store.hpp"

using namespace rftdem::uq;

namespace {
RealizationRecord campaign_record(int realization) {
    RealizationRecord r;
    r.sweep_point = realization % 20;
    r.realization = realization / 20;
    r.seed = 0x9e3779b97f4a7c15ULL * static_cast<std::uint64_t>(realization + 1);
    r.diameter_m = 1.18e-3;
    r.crushing_force_n = 60 + 0.001 * realization;
    r.crushing_strength_mpa = r.crushing_force_n / 1.3924;
    r.bonds_total = 9000;
    r.bonds_broken_tension = 250;
    r.bonds_broken_shear = 50;
    r.steps = 200000;
    for (int k = 0; k < 200; ++k) {
        r.curve_displacement_m.push_back(1e-7 * k);
        r.curve_force_n.push_back(0.3 * k);
    }
    for (int k = 0; k < 300; ++k) {
        BreakRecord b;
        b.step = 1000 * k;
        b.time_s = 1e-8 * k;
        b.plate_displacement_m = 3e-9 * k;
        b.x_m = 1e-6 * k, b.y_m = -1e-6 * k, b.z_m = 2e-6 * k;
        b.tension = k % 3 != 0;
        b.coefficient = 0.5 + 1e-3 * k;
        r.breaks.push_back(b);
    }
    return r;
}
}  // namespace

int main(int argc, char** argv) {
    const int records = argc > 1 ? std::atoi(argv[1]) : 10000;
    const int every = argc > 2 ? std::max(1, std::atoi(argv[2])) : 1000;
    const int batch = argc > 3 ? std::max(1, std::atoi(argv[3])) : 1;
    const auto dir = std::filesystem::temp_directory_path() / "rftdem-bench-store";
    std::filesystem::remove_all(dir);
    std::filesystem::create_directories(dir);
    const auto path = dir / "results.h5";
    using Clock = std::chrono::steady_clock;
    const auto start = Clock::now();
    ResultsStore store = ResultsStore::open(path, "[bench]\n", "bench");
    fmt::print("batch {}\n{:>9} {:>14} {:>14} {:>10} {:>10}\n", batch, "records", "ms per record",
               "worst append", "file MB", "total s");
    double block = 0, worst = 0;
    int in_block = 0;
    for (int k = 0; k < records; k += batch) {
        std::vector<RealizationRecord> rs;
        for (int j = k; j < std::min(records, k + batch); ++j) rs.push_back(campaign_record(j));
        const auto t0 = Clock::now();
        store.append(rs);
        const double ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
        block += ms;
        worst = std::max(worst, ms);
        in_block += static_cast<int>(rs.size());
        const int done = k + static_cast<int>(rs.size());
        if (in_block >= every || done == records) {
            const int n = in_block;
            in_block = 0;
            fmt::print("{:>9} {:>14.3f} {:>14.2f} {:>10.1f} {:>10.1f}\n", done, block / n, worst,
                       static_cast<double>(std::filesystem::file_size(path)) / 1e6,
                       std::chrono::duration<double>(Clock::now() - start).count());
            std::fflush(stdout);
            block = worst = 0;
        }
    }
    std::filesystem::remove_all(dir);
}
