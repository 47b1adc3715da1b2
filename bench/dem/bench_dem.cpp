// Benchmark of the DEM engine: not a test. Prints, for each particle size,
// balls, bonds, time step, steps to failure, ball-steps per CPU-second, crush time,
// peak memory and where the time goes; optionally the quasi-static check (sigma at
// the default plate velocity and at half of it).
//
//   bench_dem [--cache DIR] [--sizes 1.0,1.18,1.8] [--velocity V] [--safety S] [--halve]
//             [--inertia-scale S] [--max-steps N] [--repeat N] [--rebuild-packing] [--vtk DIR]
//             [--prefetch auto|on|off]
//
// --prefetch sets whether the bond kernel prefetches its next block (default auto: it times
// itself both ways and keeps the faster; dem/bond_law.hpp). The results are the same.
// --repeat N runs each crush N times (identical results, bit for bit) and prints a
// row per run plus the minimum, median and maximum throughput: on a shared machine
// the speed of one binary drifts by tens of per cent, so quote the median.
#include <sys/resource.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <fstream>
#include <string>
#include <vector>

#include "dem/crush.hpp"
#include "dem/packing.hpp"
#include "dem/specimen.hpp"

using namespace rftdem::dem;

namespace {
double cpu_seconds() {
    timespec ts;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
    return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}
double peak_rss_mib() {
    rusage u;
    getrusage(RUSAGE_SELF, &u);
    return static_cast<double>(u.ru_maxrss) / 1024.0;
}
// The processor and the vector instructions the build uses: the same machine kind has come
// with processors whose throughput differs 2-3x, so a rate is quoted with them.
std::string machine_line() {
    std::ifstream in("/proc/cpuinfo");
    std::string line, model = "unknown processor", family, number;
    auto value = [](const std::string& l) {
        const auto c = l.find(':');
        return c == std::string::npos ? std::string() : l.substr(std::min(c + 2, l.size()));
    };
    while (std::getline(in, line)) {
        if (line.rfind("model name", 0) == 0 && model == "unknown processor") model = value(line);
        if (line.rfind("cpu family", 0) == 0 && family.empty()) family = value(line);
        if (line.rfind("model\t", 0) == 0 && number.empty()) number = value(line);
    }
#if defined(__AVX512F__)
    const char* isa = "AVX-512";
#elif defined(__AVX2__)
    const char* isa = "AVX2";
#else
    const char* isa = "SSE2";
#endif
    return model + " (family " + family + ", model " + number + "), built for " + isa;
}
std::vector<double> parse_list(const std::string& s) {
    std::vector<double> v;
    std::size_t p = 0;
    while (p < s.size()) {
        std::size_t q = s.find(',', p);
        if (q == std::string::npos) q = s.size();
        v.push_back(std::stod(s.substr(p, q - p)));
        p = q + 1;
    }
    return v;
}
}  // namespace

int main(int argc, char** argv) {
    std::string cache = "packing-cache";
    std::vector<double> sizes_mm = {1.0, 1.18, 1.8};
    CrushSettings settings;
    bool halve = false, rebuild = false;
    int repeat = 1;
    double inertia_scale = 1.0;
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        auto next = [&]() -> std::string {
            if (i + 1 >= argc) {
                std::fprintf(stderr, "%s needs a value\n", a.c_str());
                std::exit(2);
            }
            return argv[++i];
        };
        if (a == "--cache")
            cache = next();
        else if (a == "--sizes")
            sizes_mm = parse_list(next());
        else if (a == "--velocity")
            settings.plate_velocity_m_per_s = std::stod(next());
        else if (a == "--safety")
            settings.time_step_safety = std::stod(next());
        else if (a == "--inertia-scale")
            inertia_scale = std::stod(next());
        else if (a == "--halve")
            halve = true;
        else if (a == "--max-steps")
            settings.max_steps = std::stoll(next());
        else if (a == "--rebuild-packing")
            rebuild = true;
        else if (a == "--repeat") {
            repeat = std::stoi(next());
            if (repeat < 1) {
                std::fprintf(stderr, "--repeat must be >= 1\n");
                return 2;
            }
        } else if (a == "--prefetch") {
            const std::string v = next();
            if (v == "auto")
                settings.bond_prefetch = BondPrefetch::automatic;
            else if (v == "on")
                settings.bond_prefetch = BondPrefetch::on;
            else if (v == "off")
                settings.bond_prefetch = BondPrefetch::off;
            else {
                std::fprintf(stderr, "--prefetch takes auto, on or off, not %s\n", v.c_str());
                return 2;
            }
        } else if (a == "--vtk") {
            settings.vtk_directory = next();
            settings.vtk_at_stop = true;
            settings.vtk_displacement_ratios = {0.0, 0.01};
        } else {
            std::fprintf(stderr, "unknown option %s\n", a.c_str());
            return 2;
        }
    }
    settings.profile = true;
    const PackingParams pp;
    auto log = [](const std::string& s) { std::fprintf(stderr, "%s\n", s.c_str()); };
    const double c0 = cpu_seconds();
    const Packing packing =
        rebuild ? build_packing(pp, log) : load_or_build_packing(pp, cache, log);
    std::printf(
        "packing: %d balls, cell %.4f mm, solid fraction %.4f, mean overlap %.4f %% of mean "
        "radius, "
        "unbalanced force ratio %.2e, coordination %.3f, built in %.1f s (this call %.1f CPU-s)\n",
        pp.ball_count, packing.cell_side_m * 1e3, packing.solid_fraction,
        100 * packing.mean_overlap_ratio, packing.unbalanced_force_ratio,
        packing.coordination_number, packing.build_seconds, cpu_seconds() - c0);
    std::printf("machine: %s\n", machine_line().c_str());
    const char* prefetch = settings.bond_prefetch == BondPrefetch::automatic ? "auto"
                           : settings.bond_prefetch == BondPrefetch::on      ? "on"
                                                                             : "off";
    std::printf(
        "plate velocity %.4g m/s, time step safety %.2f, rotational inertia scale %.3g, bond "
        "prefetch %s\n\n",
        settings.plate_velocity_m_per_s, settings.time_step_safety, inertia_scale, prefetch);
    std::printf("%6s %6s %6s %10s %9s %9s %8s %8s %10s %8s %8s | %5s %5s %5s %5s %5s %8s\n", "d_mm",
                "balls", "bonds", "dt_s", "steps", "sigma", "F_p_N", "CPU_s", "Mball-st/s",
                "broken", "RSS_MiB", "bond%", "cont%", "wall%", "srch%", "intg%", "searches");
    for (double d_mm : sizes_mm) {
        const Specimen sp = carve(packing, d_mm * 1e-3, 0.05);
        Material mat;
        mat.rotational_inertia_scale = inertia_scale;
        const BondProperties bp = BondProperties::uniform(sp.bond_count());
        std::vector<double> rates;
        CrushResult r;
        for (int rep = 0; rep < repeat; ++rep) {
            const double t0 = cpu_seconds();
            r = crush(sp, mat, bp, settings);
            const double cpu = cpu_seconds() - t0;
            const double total = r.profile_bonds_s + r.profile_contacts_s + r.profile_walls_s +
                                 r.profile_search_s + r.profile_integration_s;
            rates.push_back(1e-6 * r.ball_count * static_cast<double>(r.steps) / cpu);
            std::printf(
                "%6.2f %6d %6d %10.3e %9lld %9.3f %8.3f %8.2f %10.2f %8d %8.1f | %5.1f %5.1f %5.1f "
                "%5.1f %5.1f %8lld  (%s)\n",
                d_mm, r.ball_count, r.bonds_total, r.time_step_s, static_cast<long long>(r.steps),
                r.crushing_strength_mpa, r.peak_force_n, cpu, rates.back(),
                r.bonds_broken_tension + r.bonds_broken_shear, peak_rss_mib(),
                100 * r.profile_bonds_s / total, 100 * r.profile_contacts_s / total,
                100 * r.profile_walls_s / total, 100 * r.profile_search_s / total,
                100 * r.profile_integration_s / total, static_cast<long long>(r.neighbour_rebuilds),
                r.stop_reason.c_str());
            std::fflush(stdout);
        }
        if (repeat > 1) {
            std::sort(rates.begin(), rates.end());
            const std::size_t h = rates.size() / 2;
            const double median = rates.size() % 2 ? rates[h] : 0.5 * (rates[h - 1] + rates[h]);
            std::printf(
                "       %.2f mm over %d runs: M ball-steps/CPU-s min %.2f, median %.2f, max %.2f\n",
                d_mm, repeat, rates.front(), median, rates.back());
            std::fflush(stdout);
        }
        if (halve) {
            CrushSettings slow = settings;
            slow.plate_velocity_m_per_s *= 0.5;
            const CrushResult h = crush(sp, mat, bp, slow);
            std::printf(
                "       quasi-static check: sigma %.3f MPa at v, %.3f MPa at v/2: change %.2f %% "
                "(%lld steps at v/2)\n",
                r.crushing_strength_mpa, h.crushing_strength_mpa,
                100 * (r.crushing_strength_mpa - h.crushing_strength_mpa) / h.crushing_strength_mpa,
                static_cast<long long>(h.steps));
            std::fflush(stdout);
        }
    }
    return 0;
}
