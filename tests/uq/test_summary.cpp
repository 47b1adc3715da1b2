// The statistics of a study's records (uq::summarize): only real failures are strengths,
// too few failures give no intervals, and the notes say so.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>

#include "uq/run/runner.hpp"
#include "uq/stats/size_effect.hpp"
#include "uq/stats/weibull.hpp"

using namespace rftdem::uq;

namespace {

Study one_cell(int realizations) {
    Study s = parse_study("[monte_carlo]\nrealizations = " + std::to_string(realizations) + "\n",
                          "s.toml");
    return s;
}

// N records of a Weibull(m = 3, sigma_c = 20) sample at evenly spaced quantiles (the
// fit recovers the law closely), the last `unfailed` of them stopped at the displacement limit.
std::vector<RealizationRecord> records(int n, int unfailed) {
    std::vector<RealizationRecord> out;
    for (int i = 0; i < n; ++i) {
        RealizationRecord r;
        r.sweep_point = 0;
        r.realization = i;
        r.diameter_m = 1.18e-3;
        r.crushing_strength_mpa = weibull_quantile((i + 0.5) / n, 3.0, 20.0);
        r.failed_by_drop = i < n - unfailed;
        if (!r.failed_by_drop) r.crushing_strength_mpa = 0.1;  // a peak that is no strength
        r.steps = 1000;
        r.wall_seconds = 1;
        r.time_step_s = 1e-8;
        out.push_back(r);
    }
    return out;
}

double metric(const SweepPointSummary& s, const std::string& name) {
    for (const auto& m : s.metrics)
        if (m.name == name) return m.value;
    return std::nan("");
}

}  // namespace

TEST_CASE("crushes that did not fail are left out of the fit and counted", "[summary]") {
    const auto all = summarize(one_cell(30), records(30, 0));
    const auto censored = summarize(one_cell(30), records(30, 2));
    REQUIRE(all.size() == 1);
    CHECK(all[0].realizations == 30);
    CHECK(censored[0].realizations == 28);
    CHECK(metric(censored[0], "dem.unfailed_crushes") == 2);
    // Two 0.1 MPa "strengths" among values near 20 would drag m far below 3; left out, the fit
    // is that of the 28 failures: sigma_c within 10 % of 20 and m within 25 % of 3 (the
    // least-squares estimate from 28 evenly spaced quantiles of the law).
    CHECK(censored[0].lsq.characteristic_strength == Approx(20.0).epsilon(0.10));
    CHECK(censored[0].lsq.weibull_modulus == Approx(3.0).epsilon(0.25));
    const auto notes = summary_notes(censored);
    REQUIRE(notes.size() == 1);
    CHECK_THAT(notes[0], Catch::Contains("2 crush(es) ended without failure"));
    CHECK(cells_without_fit(one_cell(30), censored).empty());
}

TEST_CASE("too few failures give no intervals, never zero-width ones", "[summary]") {
    // Two distinct values: a bootstrap would resample them into [lowest, highest] of the
    // same two numbers, often a zero-width interval; rftdem gives none.
    const auto two = summarize(one_cell(2), records(2, 0));
    CHECK(std::isfinite(two[0].lsq.weibull_modulus));
    CHECK(std::isnan(two[0].intervals.lsq_weibull_modulus.lower));
    CHECK_THAT(summary_notes(two).at(0), Catch::Contains("too few for intervals"));
    const auto eight = summarize(one_cell(8), records(8, 0));
    CHECK(eight[0].intervals.lsq_weibull_modulus.width() > 0);
    CHECK_THAT(summary_notes(eight).at(0), Catch::Contains("approximate"));
    CHECK_THAT(summary_table(eight), Catch::Contains("note:"));
}

TEST_CASE("a cell where nothing failed has no strength and is reported", "[summary]") {
    const auto none = summarize(one_cell(4), records(4, 4));
    CHECK(none[0].realizations == 0);
    CHECK(std::isnan(none[0].lsq.characteristic_strength));
    const auto missing = cells_without_fit(one_cell(4), none);
    REQUIRE(missing.size() == 1);
    CHECK_THAT(missing[0], Catch::Contains("0 real failure(s)"));
}

TEST_CASE("paired size-effect slope: each realization's own slope across the sizes") {
    // Three sizes, 8 realizations: sigma_i(d) = c_i d^(b + e_i) with a realization-level
    // level c_i (the field's) and slope deviations e_i of mean 0. The paired slope is the mean
    // of the b + e_i exactly (each realization's points lie on a line), and its t interval
    // the one of those 8 values; c_i, however large, does not enter.
    Study s = parse_study(
        "[specimen]\ndiameters_mm = [1.0, 1.2, 1.5]\n[monte_carlo]\nrealizations = 8\n", "s.toml");
    const double b = -0.3;
    const double dev[8] = {0.05, -0.05, 0.1, -0.1, 0.02, -0.02, 0.0, 0.0};
    std::vector<RealizationRecord> recs;
    for (int k = 0; k < 3; ++k) {
        const double d = s.specimen.diameters_mm[static_cast<std::size_t>(k)];
        for (int i = 0; i < 8; ++i) {
            RealizationRecord r;
            r.sweep_point = k;
            r.realization = i;
            r.diameter_m = d * 1e-3;
            r.crushing_strength_mpa = (10.0 + 5.0 * i) * std::pow(d, b + dev[i]);
            r.failed_by_drop = true;
            recs.push_back(r);
        }
    }
    const auto out = summarize(s, recs);
    REQUIRE(out.size() == 3);
    double sd = 0;
    for (double e : dev) sd += e * e;
    sd = std::sqrt(sd / 7);
    const double half = student_t_quantile(0.975, 7) * sd / std::sqrt(8.0);
    for (const auto& c : out) {
        CHECK(metric(c, "size_effect.paired_slope") == Approx(b).margin(1e-12));
        CHECK(metric(c, "size_effect.paired_slope_upper") - b == Approx(half).epsilon(1e-9));
        CHECK(metric(c, "size_effect.paired_realizations") == 8);
    }
}

TEST_CASE("crushed fields that are a lucky draw are measured and named", "[summary]") {
    // 12 crushes whose fields' mean coefficient sits at exp(0.1), among 400 draws whose other
    // ln(mean) alternate +-0.2 (mean about 0.003, sd about 0.198): z is about 1.7, below the
    // note's 2; at exp(0.15) it is about 2.6 and the summary says so. The z checked is computed
    // here from the same numbers.
    for (double shift : {0.1, 0.15}) {
        Study s = parse_study(
            "[field]\ncov = 0.3\n[monte_carlo]\nrealizations = 12\nestimator = "
            "\"control_variate\"\nfield_draws = 400\n",
            "s.toml");
        std::vector<FieldDrawRecord> draws;
        for (int i = 0; i < 400; ++i) {
            FieldDrawRecord d;
            d.realization = i;
            d.mean = std::exp(i < 12 ? shift : (i % 2 == 0 ? 0.2 : -0.2));
            draws.push_back(d);
        }
        // The draws' ln(mean) as the summary sees them: 12 at `shift`, 388 at +-0.2.
        double md = 0, vd = 0;
        for (const auto& d : draws) md += std::log(d.mean) / 400;
        for (const auto& d : draws) vd += std::pow(std::log(d.mean) - md, 2) / 399;
        const double z = (shift - md) / std::sqrt(vd / 12);
        const auto out = summarize(s, records(12, 0), {}, draws);
        CHECK(metric(out[0], "field.crushed_mean_z") == Approx(z).epsilon(1e-12));
        const auto notes = summary_notes(out);
        const bool named = std::any_of(notes.begin(), notes.end(), [](const std::string& n) {
            return n.find("the crushed fields are a strong draw") != std::string::npos;
        });
        CHECK(named == (z >= 2));
    }
}
