// The control-variate estimator against plain Monte Carlo on a large reference (docs/model.md
// 5.3). For each cell of a results file that holds field draws and many crushes (the
// reference, N of them), the crushes are cut into disjoint blocks of n consecutive
// realizations; each block is estimated twice, plain moments of its n crushes and the control
// variate (its n crushes and all the cell's draws), and compared with the plain moments of all
// N crushes. Printed as a Markdown table per block size:
//   - the mean and the spread (sd over blocks) of each estimate of sigma_c and m;
//   - how often a block's 95 % interval holds the reference value, and how often the
//     block's control-variate estimate lies inside the reference's own interval;
//   - "worth": the mean over blocks of (plain width / cv width)^2, the plain crushes one
//     controlled crush replaces.
//
//   cv_validation RESULTS.h5 [--controls mean,low_mean] [--blocks 10,20,30,60] [--resamples 1000]
//                 [--subsets 200]
//
// With --low-fidelity LOW.h5 it validates multi-fidelity Monte Carlo instead (docs/model.md
// 5): the control is the strength of LOW.h5's crush of the same field. A block of n reference
// crushes takes its n paired low-fidelity crushes and an equal share of LOW.h5's realizations
// beyond the reference's (disjoint between blocks, so the blocks are independent); a random
// subset takes n reference crushes and as many extra low-fidelity crushes as a block, at random.
//
//   cv_validation RESULTS.h5 --low-fidelity LOW.h5 [--blocks 12,20,30] [--resamples 1000]
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "calibration/section.hpp"
#include "uq/report/multi_fidelity.hpp"
#include "uq/stats/control_variate.hpp"
#include "uq/store/results_store.hpp"
#include "uq/study/study.hpp"

using namespace rftdem::uq;

namespace {

std::vector<std::string> split(const std::string& s) {
    std::vector<std::string> out;
    std::stringstream in(s);
    for (std::string item; std::getline(in, item, ',');) out.push_back(item);
    return out;
}

struct Spread {
    double sum = 0, sum2 = 0;
    int n = 0;
    void add(double v) {
        sum += v;
        sum2 += v * v;
        ++n;
    }
    double mean() const { return sum / n; }
    double sd() const {
        return n > 1 ? std::sqrt(std::max(0.0, (sum2 - sum * sum / n) / (n - 1))) : NAN;
    }
};

std::vector<RealizationRecord> pick(const std::vector<const RealizationRecord*>& from,
                                    const std::vector<std::size_t>& rows) {
    std::vector<RealizationRecord> out;
    for (std::size_t k : rows) out.push_back(*from[k]);
    return out;
}

std::vector<std::size_t> range(std::size_t begin, std::size_t end) {
    std::vector<std::size_t> out;
    for (std::size_t k = begin; k < end; ++k) out.push_back(k);
    return out;
}

// Multi-fidelity blocks and random subsets of one results file against its own N crushes.
int validate_multi_fidelity(const char* high_path, const char* low_path,
                            const std::vector<int>& blocks, int resamples, int subsets) {
    const ResultsFile high_file = ResultsStore::read(high_path);
    const ResultsFile low_file = ResultsStore::read(low_path);
    const Study high = parse_study(high_file.study_text, high_path);
    const Study low = parse_study(low_file.study_text, low_path);
    FidelityOptions options;
    options.resamples = resamples;
    std::map<int, std::vector<const RealizationRecord*>> hi, lo;
    for (const auto& r : high_file.records)
        if (r.failed_by_drop) hi[r.sweep_point].push_back(&r);
    for (const auto& r : low_file.records)
        if (r.failed_by_drop) lo[r.sweep_point].push_back(&r);
    auto by_realization = [](const RealizationRecord* a, const RealizationRecord* b) {
        return a->realization < b->realization;
    };
    std::printf("%s against %s as the low fidelity, %d bootstrap resamples\n\n", high_path,
                low_path, resamples);
    for (auto& [cell, h] : hi) {
        auto& l = lo[cell];
        std::sort(h.begin(), h.end(), by_realization);
        std::sort(l.begin(), l.end(), by_realization);
        // Low-fidelity rows: the pairs of reference row k, and the extra ones beyond.
        std::map<int, std::size_t> low_row;
        for (std::size_t k = 0; k < l.size(); ++k) low_row[l[k]->realization] = k;
        const int top = h.empty() ? 0 : h.back()->realization;
        std::vector<std::size_t> paired, extra;
        std::vector<std::size_t> kept;  // reference rows that have a pair
        for (std::size_t k = 0; k < h.size(); ++k)
            if (const auto it = low_row.find(h[k]->realization); it != low_row.end()) {
                kept.push_back(k);
                paired.push_back(it->second);
            }
        for (std::size_t k = 0; k < l.size(); ++k)
            if (l[k]->realization > top) extra.push_back(k);
        const std::size_t n_all = kept.size();
        if (n_all < 20 || extra.empty()) continue;
        std::vector<std::size_t> all_low = paired;
        all_low.insert(all_low.end(), extra.begin(), extra.end());
        const auto ref = multi_fidelity(high, pick(h, kept), low, pick(l, all_low), options)[0];
        std::printf(
            "cell %d (%s): reference N = %zu crushes, %zu low-fidelity crushes (%zu beyond the "
            "reference's realizations); rho = %.3f, low-fidelity bias x%.3f, w = %.3f by work "
            "(%.3f by seconds); plain moments of the N: sigma_c = %.2f [%.2f, %.2f] MPa, m = %.2f "
            "[%.2f, %.2f]; multi-fidelity on all: sigma_c = %.2f [%.2f, %.2f], m = %.2f [%.2f, "
            "%.2f]\n\n",
            cell, ref.label.c_str(), n_all, all_low.size(), extra.size(), ref.correlation,
            ref.low_bias, ref.cost_ratio, ref.seconds_ratio, ref.fit.plain.characteristic_strength,
            ref.fit.plain.characteristic_strength_interval.lower,
            ref.fit.plain.characteristic_strength_interval.upper, ref.fit.plain.weibull_modulus,
            ref.fit.plain.weibull_modulus_interval.lower,
            ref.fit.plain.weibull_modulus_interval.upper,
            ref.fit.controlled.characteristic_strength,
            ref.fit.controlled.characteristic_strength_interval.lower,
            ref.fit.controlled.characteristic_strength_interval.upper,
            ref.fit.controlled.weibull_modulus, ref.fit.controlled.weibull_modulus_interval.lower,
            ref.fit.controlled.weibull_modulus_interval.upper);
        // The reference is the multi-fidelity estimate on every crush, not the plain moments
        // of the N: those carry the luck of the N crushed fields (how far their low-fidelity
        // mean lies from that of all the low-fidelity fields), which is what the method
        // removes. The plain blocks are judged against the same value, side by side.
        const double ref_s = ref.fit.controlled.characteristic_strength,
                     ref_m = ref.fit.controlled.weibull_modulus;
        double luck = 0;
        {
            double sum_p = 0, sum_a = 0, ss_a = 0;
            for (std::size_t k : paired) sum_p += std::log(l[k]->crushing_strength_mpa);
            for (std::size_t k : all_low) {
                const double v = std::log(l[k]->crushing_strength_mpa);
                sum_a += v;
                ss_a += v * v;
            }
            const double na = static_cast<double>(all_low.size()),
                         np = static_cast<double>(paired.size());
            const double mean_a = sum_a / na, var_a = (ss_a - na * mean_a * mean_a) / (na - 1);
            luck = (sum_p / np - mean_a) / std::sqrt(var_a * (1 / np - 1 / na));
        }
        std::printf(
            "the N crushed fields' luck: their mean low-fidelity ln sigma lies %.2f standard "
            "errors from the mean over all %zu low-fidelity crushes\n\n",
            luck, all_low.size());
        std::printf(
            "| n | M | blocks | rho (mean) | sigma_c plain: mean (sd) | sigma_c multi-fid.: mean "
            "(sd) | m plain: mean (sd) | m multi-fid.: mean (sd) | multi-fid. interval holds ref. "
            "sigma_c / m | plain interval holds ref. sigma_c / m | worth sigma_c / m | saving "
            "(mean) |\n|---|---|---|---|---|---|---|---|---|---|---|---|\n");
        for (int n : blocks) {
            const std::size_t count = n_all / static_cast<std::size_t>(n);
            if (count < 2) continue;
            const std::size_t share = extra.size() / count;
            Spread rho, ps, cs, pm, cm, ws, wm, sv;
            int hold_s = 0, hold_m = 0, plain_s = 0, plain_m = 0;
            for (std::size_t b = 0; b < count; ++b) {
                std::vector<std::size_t> hrows, lrows;
                for (std::size_t k = b * n; k < (b + 1) * n; ++k) {
                    hrows.push_back(kept[k]);
                    lrows.push_back(paired[k]);
                }
                for (std::size_t k = b * share; k < (b + 1) * share; ++k) lrows.push_back(extra[k]);
                options.seed = 1000 + b;
                const auto f =
                    multi_fidelity(high, pick(h, hrows), low, pick(l, lrows), options)[0];
                rho.add(f.correlation);
                ps.add(f.fit.plain.characteristic_strength);
                cs.add(f.fit.controlled.characteristic_strength);
                pm.add(f.fit.plain.weibull_modulus);
                cm.add(f.fit.controlled.weibull_modulus);
                ws.add(f.fit.strength_equivalent_crushes);
                wm.add(f.fit.modulus_equivalent_crushes);
                sv.add(f.measured_saving);
                hold_s += f.fit.controlled.characteristic_strength_interval.contains(ref_s);
                hold_m += f.fit.controlled.weibull_modulus_interval.contains(ref_m);
                plain_s += f.fit.plain.characteristic_strength_interval.contains(ref_s);
                plain_m += f.fit.plain.weibull_modulus_interval.contains(ref_m);
            }
            std::printf(
                "| %d | %zu | %zu | %.3f | %.2f (%.2f) | %.2f (%.2f) | %.2f (%.2f) | %.2f (%.2f) | "
                "%d/%zu / %d/%zu | %d/%zu / %d/%zu | %.1f / %.1f | %.2fx |\n",
                n, n + share, count, rho.mean(), ps.mean(), ps.sd(), cs.mean(), cs.sd(), pm.mean(),
                pm.sd(), cm.mean(), cm.sd(), hold_s, count, hold_m, count, plain_s, count, plain_m,
                count, ws.mean(), wm.mean(), sv.mean());
        }
        // Random subsets: the spread of each estimator measured over many draws, against the
        // worth the bootstrap intervals claim (the finite-population factor cancels in the ratio).
        std::printf(
            "\n| n | M | random subsets | sd of ln sigma_c plain / multi-fid. | measured worth "
            "sigma_c | claimed worth sigma_c | sd of m plain / multi-fid. | measured worth m | "
            "claimed worth m |\n|---|---|---|---|---|---|---|---|---|\n");
        SplitMix64 g(99 + static_cast<std::uint64_t>(cell));
        for (int n : blocks) {
            const std::size_t count = n_all / static_cast<std::size_t>(n);
            if (count < 2) continue;
            const std::size_t share = extra.size() / count;
            Spread ps, cs, pm, cm, ws, wm;
            for (int k = 0; k < subsets; ++k) {
                auto shuffled = [&](std::size_t size, std::size_t take) {
                    std::vector<std::size_t> order = range(0, size);
                    for (std::size_t i = 0; i < take; ++i)
                        std::swap(order[i], order[i + g.below(size - i)]);
                    order.resize(take);
                    return order;
                };
                std::vector<std::size_t> hrows, lrows;
                for (std::size_t i : shuffled(n_all, static_cast<std::size_t>(n))) {
                    hrows.push_back(kept[i]);
                    lrows.push_back(paired[i]);
                }
                for (std::size_t i : shuffled(extra.size(), share)) lrows.push_back(extra[i]);
                options.seed = 5000 + static_cast<std::uint64_t>(k);
                const auto f =
                    multi_fidelity(high, pick(h, hrows), low, pick(l, lrows), options)[0];
                ps.add(std::log(f.fit.plain.characteristic_strength));
                cs.add(std::log(f.fit.controlled.characteristic_strength));
                pm.add(f.fit.plain.weibull_modulus);
                cm.add(f.fit.controlled.weibull_modulus);
                ws.add(f.fit.strength_equivalent_crushes);
                wm.add(f.fit.modulus_equivalent_crushes);
            }
            std::printf(
                "| %d | %zu | %d | %.4f / %.4f | %.1f | %.1f | %.3f / %.3f | %.1f | %.1f |\n", n,
                n + share, subsets, ps.sd(), cs.sd(), ps.sd() * ps.sd() / (cs.sd() * cs.sd()),
                ws.mean(), pm.sd(), cm.sd(), pm.sd() * pm.sd() / (cm.sd() * cm.sd()), wm.mean());
        }
        std::printf("\n");
    }
    return 0;
}

}  // namespace

int main(int argc, char** argv) {
    // results files of calibrated studies carry their [calibration] table
    rftdem::calibration::declare_section();
    if (argc < 2) {
        std::fprintf(
            stderr,
            "usage: cv_validation RESULTS.h5 [--controls a,b] [--blocks 10,20] [--resamples N]\n");
        return 2;
    }
    std::vector<std::string> controls{"mean", "low_mean"};
    std::vector<int> blocks{10, 15, 20, 30, 40, 60};
    int resamples = 1000, subsets = 200;
    std::string low_fidelity;
    for (int i = 2; i + 1 < argc; i += 2) {
        const std::string flag = argv[i], value = argv[i + 1];
        if (flag == "--low-fidelity")
            low_fidelity = value;
        else if (flag == "--controls")
            controls = split(value);
        else if (flag == "--blocks") {
            blocks.clear();
            for (const auto& b : split(value)) blocks.push_back(std::stoi(b));
        } else if (flag == "--resamples")
            resamples = std::stoi(value);
        else if (flag == "--subsets")
            subsets = std::stoi(value);
        else {
            std::fprintf(stderr, "cv_validation: unknown option %s\n", flag.c_str());
            return 2;
        }
    }
    if (!low_fidelity.empty())
        return validate_multi_fidelity(argv[1], low_fidelity.c_str(), blocks, resamples, subsets);
    const ResultsFile file = ResultsStore::read(argv[1]);
    if (file.field_draws.empty()) {
        std::fprintf(stderr,
                     "cv_validation: %s holds no field draws (run it with monte_carlo.estimator = "
                     "\"control_variate\")\n",
                     argv[1]);
        return 1;
    }
    ControlVariateSettings settings;
    const auto& names = control_statistic_names();
    for (const auto& c : controls) {
        const auto it = std::find(names.begin(), names.end(), c);
        if (it == names.end()) {
            std::fprintf(stderr, "cv_validation: unknown control '%s'\n", c.c_str());
            return 2;
        }
        settings.controls.push_back(static_cast<int>(it - names.begin()));
    }
    settings.resamples = resamples;
    settings.min_r_squared = -1;  // always use it: the point is to measure it

    std::map<int, std::vector<const RealizationRecord*>> crushes;
    for (const auto& r : file.records)
        if (r.failed_by_drop) crushes[r.sweep_point].push_back(&r);
    std::map<int, std::map<int, std::vector<double>>> stats;
    for (const auto& d : file.field_draws) stats[d.sweep_point][d.realization] = d.statistics();

    std::printf("%s: controls %s, %d bootstrap resamples\n\n", argv[1],
                fmt::format("{}", fmt::join(controls, "+")).c_str(), resamples);
    for (const auto& [cell, recs] : crushes) {
        std::vector<double> y;
        std::vector<std::vector<double>> x, draws;
        for (const auto* r : recs) {
            const auto it = stats[cell].find(r->realization);
            if (it == stats[cell].end()) continue;
            y.push_back(r->crushing_strength_mpa);
            x.push_back(it->second);
        }
        for (const auto& [i, s] : stats[cell]) draws.push_back(s);
        if (y.size() < 20) continue;
        settings.seed = 17 + static_cast<std::uint64_t>(cell);
        const ControlVariateFit ref = fit_control_variate(y, x, draws, settings);
        std::printf(
            "cell %d: reference N = %zu crushes, %zu draws; plain moments sigma_c = %.2f [%.2f, "
            "%.2f] MPa, "
            "m = %.2f [%.2f, %.2f]; with the control variate on all N: sigma_c = %.2f, m = %.2f, "
            "R^2 = %.2f\n\n",
            cell, y.size(), draws.size(), ref.plain.characteristic_strength,
            ref.plain.characteristic_strength_interval.lower,
            ref.plain.characteristic_strength_interval.upper, ref.plain.weibull_modulus,
            ref.plain.weibull_modulus_interval.lower, ref.plain.weibull_modulus_interval.upper,
            ref.controlled.characteristic_strength, ref.controlled.weibull_modulus, ref.r_squared);
        std::printf(
            "| n | blocks | R^2 (mean) | sigma_c plain: mean (sd) | sigma_c cv: mean (sd) | m "
            "plain: mean (sd) | "
            "m cv: mean (sd) | cv interval holds ref. sigma_c / m | cv estimate in ref. interval "
            "sigma_c / m | "
            "worth sigma_c / m |\n|---|---|---|---|---|---|---|---|---|---|\n");
        for (int n : blocks) {
            const int count = static_cast<int>(y.size()) / n;
            if (count < 2) continue;
            Spread r2, ps, cs, pm, cm, ws, wm;
            int hold_s = 0, hold_m = 0, in_s = 0, in_m = 0;
            for (int b = 0; b < count; ++b) {
                const auto begin = static_cast<std::size_t>(b * n);
                std::vector<double> yb(
                    y.begin() + static_cast<std::ptrdiff_t>(begin),
                    y.begin() + static_cast<std::ptrdiff_t>(begin + static_cast<std::size_t>(n)));
                std::vector<std::vector<double>> xb(
                    x.begin() + static_cast<std::ptrdiff_t>(begin),
                    x.begin() + static_cast<std::ptrdiff_t>(begin + static_cast<std::size_t>(n)));
                settings.seed = 1000 + static_cast<std::uint64_t>(b);
                const auto f = fit_control_variate(yb, xb, draws, settings);
                r2.add(f.r_squared);
                ps.add(f.plain.characteristic_strength);
                cs.add(f.controlled.characteristic_strength);
                pm.add(f.plain.weibull_modulus);
                cm.add(f.controlled.weibull_modulus);
                ws.add(f.strength_equivalent_crushes);
                wm.add(f.modulus_equivalent_crushes);
                hold_s += f.controlled.characteristic_strength_interval.contains(
                    ref.plain.characteristic_strength);
                hold_m += f.controlled.weibull_modulus_interval.contains(ref.plain.weibull_modulus);
                in_s += ref.plain.characteristic_strength_interval.contains(
                    f.controlled.characteristic_strength);
                in_m += ref.plain.weibull_modulus_interval.contains(f.controlled.weibull_modulus);
            }
            std::printf(
                "| %d | %d | %.2f | %.2f (%.2f) | %.2f (%.2f) | %.2f (%.2f) | %.2f (%.2f) | %d/%d "
                "/ %d/%d | "
                "%d/%d / %d/%d | %.1f / %.1f |\n",
                n, count, r2.mean(), ps.mean(), ps.sd(), cs.mean(), cs.sd(), pm.mean(), pm.sd(),
                cm.mean(), cm.sd(), hold_s, count, hold_m, count, in_s, count, in_m, count,
                ws.mean(), wm.mean());
        }
        // Random subsets (without replacement) of the N crushes: many more than the disjoint
        // blocks, so the spread of each estimator is measured well. Their spreads carry the
        // same finite-population factor (1 - n/N), which cancels in the ratio: the measured
        // worth (plain variance / cv variance) against the one the bootstrap intervals claim.
        std::printf(
            "\n| n | random subsets | sd of ln sigma_c plain / cv | measured worth sigma_c | "
            "claimed worth sigma_c | "
            "sd of m plain / cv | measured worth m | claimed worth m | 95 %% half-width sigma_c "
            "plain / cv | "
            "95 %% half-width m plain / cv |\n|---|---|---|---|---|---|---|---|---|---|\n");
        SplitMix64 pick(99 + static_cast<std::uint64_t>(cell));
        for (int n : blocks) {
            if (2 * n > static_cast<int>(y.size())) continue;
            Spread ps, cs, pm, cm, ws, wm, hps, hcs, hpm, hcm;
            std::vector<std::size_t> order(y.size());
            for (int k = 0; k < subsets; ++k) {
                for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
                for (std::size_t i = 0; i < static_cast<std::size_t>(n); ++i)
                    std::swap(order[i], order[i + pick.below(order.size() - i)]);
                std::vector<double> yb;
                std::vector<std::vector<double>> xb;
                for (int i = 0; i < n; ++i) {
                    yb.push_back(y[order[static_cast<std::size_t>(i)]]);
                    xb.push_back(x[order[static_cast<std::size_t>(i)]]);
                }
                settings.seed = 5000 + static_cast<std::uint64_t>(k);
                const auto f = fit_control_variate(yb, xb, draws, settings);
                ps.add(std::log(f.plain.characteristic_strength));
                cs.add(std::log(f.controlled.characteristic_strength));
                pm.add(f.plain.weibull_modulus);
                cm.add(f.controlled.weibull_modulus);
                ws.add(f.strength_equivalent_crushes);
                wm.add(f.modulus_equivalent_crushes);
                auto rel = [](const ConfidenceInterval& iv, double v) {
                    return 0.5 * iv.width() / v;
                };
                hps.add(
                    rel(f.plain.characteristic_strength_interval, f.plain.characteristic_strength));
                hcs.add(rel(f.controlled.characteristic_strength_interval,
                            f.controlled.characteristic_strength));
                hpm.add(rel(f.plain.weibull_modulus_interval, f.plain.weibull_modulus));
                hcm.add(rel(f.controlled.weibull_modulus_interval, f.controlled.weibull_modulus));
            }
            std::printf(
                "| %d | %d | %.4f / %.4f | %.1f | %.1f | %.3f / %.3f | %.1f | %.1f | %.1f %% / "
                "%.1f %% | %.1f %% / %.1f %% |\n",
                n, subsets, ps.sd(), cs.sd(), ps.sd() * ps.sd() / (cs.sd() * cs.sd()), ws.mean(),
                pm.sd(), cm.sd(), pm.sd() * pm.sd() / (cm.sd() * cm.sd()), wm.mean(),
                100 * hps.mean(), 100 * hcs.mean(), 100 * hpm.mean(), 100 * hcm.mean());
        }
        std::printf("\n");
    }
    return 0;
}
