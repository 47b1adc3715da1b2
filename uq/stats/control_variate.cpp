#include "uq/stats/control_variate.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>
#include <stdexcept>

#include <Eigen/Dense>
#include <fmt/format.h>

#include "uq/stats/size_effect.hpp"

namespace rftdem::uq {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// Share of the balls whose mean is the smoothed minimum: enough balls to average out one
// unlucky ball (about 20 at 0.6 mm, 1400 at 1.8 mm), few enough to stay in the weak tail.
constexpr double kLowTail = 0.05;

// Mean and covariance of the rows `rows` (indices into x), columns `cols`.
void moments(const std::vector<std::vector<double>>& x, std::span<const std::size_t> rows,
             const std::vector<int>& cols, Eigen::VectorXd& mean, Eigen::MatrixXd& cov) {
    const auto p = static_cast<Eigen::Index>(cols.size());
    mean = Eigen::VectorXd::Zero(p);
    cov = Eigen::MatrixXd::Zero(p, p);
    for (std::size_t r : rows)
        for (Eigen::Index j = 0; j < p; ++j)
            mean[j] += x[r][static_cast<std::size_t>(cols[static_cast<std::size_t>(j)])];
    mean /= static_cast<double>(rows.size());
    Eigen::VectorXd d(p);
    for (std::size_t r : rows) {
        for (Eigen::Index j = 0; j < p; ++j)
            d[j] = x[r][static_cast<std::size_t>(cols[static_cast<std::size_t>(j)])] - mean[j];
        cov.noalias() += d * d.transpose();
    }
    cov /= static_cast<double>(rows.size() > 1 ? rows.size() - 1 : 1);
}

struct Estimate {
    double mean_plain = kNaN, sd_plain = kNaN;  // of Y over the crushes
    double mean_cv = kNaN, sd_cv = kNaN;        // regression estimate
    double r_squared = kNaN, adjusted_r_squared = kNaN;
};

// One estimate from the crushes `pairs` (indices into y / xc) and the draws `draws` (into xd).
// x rows hold ln(statistics).
Estimate estimate(std::span<const double> y, const std::vector<std::vector<double>>& xc,
                  const std::vector<std::vector<double>>& xd, std::span<const std::size_t> pairs,
                  std::span<const std::size_t> draws, const std::vector<int>& cols,
                  bool resample = false) {
    Estimate e;
    // A resample with replacement of n values has, on average, (n - 1) / n of the sample's
    // spread (its repeats add no spread): without this factor the bootstrap distribution of
    // m sits above the estimate and its intervals miss the true m far more often than they
    // should (measured on Weibull samples: 67 % coverage of a 95 % interval at n = 12).
    const double inflate =
        resample ? static_cast<double>(pairs.size()) / static_cast<double>(pairs.size() - 1) : 1.0;
    const std::size_t n = pairs.size();
    const auto p = static_cast<Eigen::Index>(cols.size());
    double ybar = 0;
    for (std::size_t k : pairs) ybar += y[k];
    ybar /= static_cast<double>(n);
    double tss = 0;
    for (std::size_t k : pairs) tss += (y[k] - ybar) * (y[k] - ybar);
    e.mean_plain = ybar;
    e.sd_plain = std::sqrt(inflate * tss / static_cast<double>(n - 1));
    if (!(tss > 0)) return e;

    Eigen::VectorXd xbar_n, xbar_m;
    Eigen::MatrixXd s_n, s_m;
    moments(xc, pairs, cols, xbar_n, s_n);
    moments(xd, draws, cols, xbar_m, s_m);
    // Normal equations of the centred regression: (n-1) S_n beta = sum (x - xbar)(y - ybar).
    Eigen::VectorXd sxy = Eigen::VectorXd::Zero(p), d(p);
    for (std::size_t k : pairs) {
        for (Eigen::Index j = 0; j < p; ++j)
            d[j] = xc[k][static_cast<std::size_t>(cols[static_cast<std::size_t>(j)])] - xbar_n[j];
        sxy += d * (y[k] - ybar);
    }
    const Eigen::MatrixXd sxx = s_n * static_cast<double>(n - 1);
    // A resample may repeat rows until the controls are collinear: the complete orthogonal
    // decomposition then gives the minimum-norm coefficients instead of failing.
    const Eigen::VectorXd beta = sxx.completeOrthogonalDecomposition().solve(sxy);
    if (!beta.allFinite()) return e;
    const double explained = beta.dot(sxy);  // regression sum of squares
    const double rss = std::max(tss - explained, 0.0);
    const double dof = static_cast<double>(n) - static_cast<double>(p) - 1;
    e.r_squared = 1 - rss / tss;
    e.adjusted_r_squared = 1 - (rss / dof) / (tss / static_cast<double>(n - 1));
    e.mean_cv = ybar + beta.dot(xbar_m - xbar_n);
    const double var = beta.dot(s_m * beta) + inflate * rss / dof;
    e.sd_cv = std::sqrt(std::max(var, 0.0));
    return e;
}

MomentWeibull from_moments(double mean_log, double sd_log) {
    MomentWeibull w;
    moment_weibull(mean_log, sd_log, w.weibull_modulus, w.characteristic_strength);
    return w;
}

}  // namespace

const std::vector<std::string>& control_statistic_names() {
    static const std::vector<std::string> names{"mean", "min", "low_mean", "cap_mean"};
    return names;
}

std::vector<double> control_statistics(std::span<const double> c, std::span<const double> z,
                                       double diameter_m) {
    if (c.empty() || c.size() != z.size())
        throw std::invalid_argument(
            fmt::format("control_statistics: {} coefficients and {} heights", c.size(), z.size()));
    double sum = 0, cap_sum = 0;
    std::size_t cap_n = 0;
    for (std::size_t i = 0; i < c.size(); ++i) {
        sum += c[i];
        if (std::abs(z[i]) >= 0.25 * diameter_m) {
            cap_sum += c[i];
            ++cap_n;
        }
    }
    std::vector<double> sorted(c.begin(), c.end());
    const auto k = std::max<std::size_t>(
        1, static_cast<std::size_t>(std::ceil(kLowTail * static_cast<double>(c.size()))));
    std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(k - 1),
                     sorted.end());
    double low = 0;
    for (std::size_t i = 0; i < k; ++i) low += sorted[i];
    const double min =
        *std::min_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(k));
    const double n = static_cast<double>(c.size());
    return {sum / n, min, low / static_cast<double>(k),
            cap_n ? cap_sum / static_cast<double>(cap_n) : sum / n};
}

Fallback fallback_of(const ControlVariateFit& f) {
    if (f.used) return Fallback::none;
    if (f.reason.find("too few") != std::string::npos) return Fallback::too_few_crushes;
    if (f.reason.find("field draws") != std::string::npos) return Fallback::too_few_draws;
    return Fallback::weak_correlation;
}

const std::vector<MetricDoc>& control_variate_metric_docs() {
    static const std::vector<MetricDoc> docs{
        {"cv.used", "1", "control variate: 1 used, 0 fell back to the plain moment estimate"},
        {"cv.fallback", "1",
         "control variate: why it fell back: 0 it did not, 1 weak correlation, 2 too few crushes, "
         "3 too few field draws"},
        {"cv.crushes", "1", "control variate: crushes (real failures) in the regression"},
        {"cv.field_draws", "1", "control variate: field draws of the cell"},
        {"cv.r_squared", "1", "control variate: R^2 of ln(sigma) on the field statistics"},
        {"cv.adjusted_r_squared", "1",
         "control variate: adjusted R^2 (compared with monte_carlo.control_min_r2)"},
        {"cv.characteristic_strength_mpa", "MPa",
         "control variate: sigma_c from the regression moments of ln(sigma)"},
        {"cv.characteristic_strength_mpa_lower", "MPa",
         "control variate: sigma_c, lower end of the bootstrap interval"},
        {"cv.characteristic_strength_mpa_upper", "MPa",
         "control variate: sigma_c, upper end of the bootstrap interval"},
        {"cv.weibull_modulus", "1", "control variate: m from the regression moments of ln(sigma)"},
        {"cv.weibull_modulus_lower", "1",
         "control variate: m, lower end of the bootstrap interval"},
        {"cv.weibull_modulus_upper", "1",
         "control variate: m, upper end of the bootstrap interval"},
        {"moments.characteristic_strength_mpa", "MPa",
         "plain moment estimate of sigma_c from the crushes alone"},
        {"moments.characteristic_strength_mpa_lower", "MPa",
         "plain moment estimate of sigma_c, lower end of the interval"},
        {"moments.characteristic_strength_mpa_upper", "MPa",
         "plain moment estimate of sigma_c, upper end of the interval"},
        {"moments.weibull_modulus", "1", "plain moment estimate of m from the crushes alone"},
        {"moments.weibull_modulus_lower", "1",
         "plain moment estimate of m, lower end of the interval"},
        {"moments.weibull_modulus_upper", "1",
         "plain moment estimate of m, upper end of the interval"},
        {"cv.strength_equivalent_crushes", "1",
         "control variate: plain crushes one crush is worth for sigma_c, (plain width / cv "
         "width)^2"},
        {"cv.modulus_equivalent_crushes", "1",
         "control variate: plain crushes one crush is worth for m, (plain width / cv width)^2"},
    };
    return docs;
}

std::vector<NamedValue> control_variate_metrics(const ControlVariateFit& f) {
    std::vector<double> v{f.used ? 1.0 : 0.0,
                          static_cast<double>(fallback_of(f)),
                          static_cast<double>(f.crushes),
                          static_cast<double>(f.draws),
                          f.r_squared,
                          f.adjusted_r_squared};
    for (const MomentWeibull* w : {&f.controlled, &f.plain})  // in the order of the docs
        v.insert(v.end(), {w->characteristic_strength, w->characteristic_strength_interval.lower,
                           w->characteristic_strength_interval.upper, w->weibull_modulus,
                           w->weibull_modulus_interval.lower, w->weibull_modulus_interval.upper});
    v.insert(v.end(), {f.strength_equivalent_crushes, f.modulus_equivalent_crushes});
    const auto& docs = control_variate_metric_docs();
    std::vector<NamedValue> out;
    for (std::size_t k = 0; k < docs.size(); ++k) out.push_back({docs[k].name, v[k]});
    return out;
}

std::optional<ControlVariateFit> control_variate_from_metrics(
    const std::vector<NamedValue>& metrics) {
    std::map<std::string, double> m;
    for (const auto& nv : metrics) m[nv.name] = nv.value;
    auto get = [&](const char* name) {
        auto it = m.find(name);
        return it == m.end() ? kNaN : it->second;
    };
    if (!std::isfinite(get("cv.used"))) return std::nullopt;
    ControlVariateFit f;
    f.used = get("cv.used") == 1;
    const auto why = static_cast<int>(get("cv.fallback"));
    f.reason = why == 1   ? "weak correlation"
               : why == 2 ? "too few crushes"
               : why == 3 ? "too few field draws"
                          : "";
    f.crushes = static_cast<int>(get("cv.crushes"));
    f.draws = static_cast<int>(get("cv.field_draws"));
    f.r_squared = get("cv.r_squared");
    f.adjusted_r_squared = get("cv.adjusted_r_squared");
    auto read = [&](const std::string& prefix, MomentWeibull& w) {
        w.characteristic_strength = get((prefix + "characteristic_strength_mpa").c_str());
        w.characteristic_strength_interval = {
            get((prefix + "characteristic_strength_mpa_lower").c_str()),
            get((prefix + "characteristic_strength_mpa_upper").c_str())};
        w.weibull_modulus = get((prefix + "weibull_modulus").c_str());
        w.weibull_modulus_interval = {get((prefix + "weibull_modulus_lower").c_str()),
                                      get((prefix + "weibull_modulus_upper").c_str())};
    };
    read("cv.", f.controlled);
    read("moments.", f.plain);
    f.strength_equivalent_crushes = get("cv.strength_equivalent_crushes");
    f.modulus_equivalent_crushes = get("cv.modulus_equivalent_crushes");
    return f;
}

void moment_weibull(double mean_log, double sd_log, double& m, double& sigma_c) {
    if (!(sd_log > 0) || !std::isfinite(mean_log)) {
        m = kNaN;
        sigma_c = kNaN;
        return;
    }
    m = std::numbers::pi / (std::sqrt(6.0) * sd_log);
    sigma_c = std::exp(mean_log + std::numbers::egamma / m);
}

ControlVariateFit fit_control_variate(std::span<const double> strengths,
                                      const std::vector<std::vector<double>>& crushed_statistics,
                                      const std::vector<std::vector<double>>& draw_statistics,
                                      const ControlVariateSettings& settings) {
    const std::size_t n = strengths.size(), m_draws = draw_statistics.size();
    const std::vector<std::string>& names =
        settings.column_names.empty() ? control_statistic_names() : settings.column_names;
    const std::size_t width = names.size();
    if (n < 3)
        throw std::invalid_argument(
            fmt::format("fit_control_variate: needs at least 3 strengths, got {}", n));
    if (crushed_statistics.size() != n)
        throw std::invalid_argument(
            fmt::format("fit_control_variate: {} strengths but {} rows of statistics", n,
                        crushed_statistics.size()));
    if (settings.controls.empty())
        throw std::invalid_argument("fit_control_variate: no control statistic chosen");
    for (int c : settings.controls)
        if (c < 0 || static_cast<std::size_t>(c) >= width)
            throw std::invalid_argument(
                fmt::format("fit_control_variate: control index {} out of range", c));
    if (settings.resamples < 10 || !(settings.confidence > 0 && settings.confidence < 1))
        throw std::invalid_argument(
            "fit_control_variate: needs >= 10 resamples and a confidence in (0, 1)");
    std::vector<double> y(n);
    for (std::size_t k = 0; k < n; ++k) {
        if (!(strengths[k] > 0) || !std::isfinite(strengths[k]))
            throw std::invalid_argument(
                fmt::format("fit_control_variate: strength {} is not positive", strengths[k]));
        y[k] = std::log(strengths[k]);
    }
    auto logs = [&](const std::vector<std::vector<double>>& rows, const char* what) {
        std::vector<std::vector<double>> out(rows.size(), std::vector<double>(width));
        for (std::size_t r = 0; r < rows.size(); ++r) {
            if (rows[r].size() != width)
                throw std::invalid_argument(
                    fmt::format("fit_control_variate: {} row {} has {} statistics, not {}", what, r,
                                rows[r].size(), width));
            for (std::size_t j = 0; j < width; ++j) {
                if (!(rows[r][j] > 0))
                    throw std::invalid_argument(fmt::format(
                        "fit_control_variate: {} row {}: statistic '{}' = {} is not positive", what,
                        r, names[j], rows[r][j]));
                out[r][j] = std::log(rows[r][j]);
            }
        }
        return out;
    };
    const auto xc = logs(crushed_statistics, "crushed");
    const auto xd = logs(draw_statistics, "draw");

    ControlVariateFit fit;
    fit.crushes = static_cast<int>(n);
    fit.draws = static_cast<int>(m_draws);
    const std::size_t p = settings.controls.size();
    std::vector<std::size_t> pairs(n), draws(m_draws);
    for (std::size_t k = 0; k < n; ++k) pairs[k] = k;
    for (std::size_t k = 0; k < m_draws; ++k) draws[k] = k;

    const bool can_regress = n >= p + 3 && m_draws > n;
    Estimate point;
    if (can_regress) {
        point = estimate(y, xc, xd, pairs, draws, settings.controls);
    } else {
        point = estimate(y, xc, xc, pairs, pairs, settings.controls);  // plain moments only
    }
    fit.r_squared = can_regress ? point.r_squared : kNaN;
    fit.adjusted_r_squared = can_regress ? point.adjusted_r_squared : kNaN;
    fit.plain = from_moments(point.mean_plain, point.sd_plain);
    if (!can_regress)
        fit.reason = n < p + 3
                         ? fmt::format("{} crushes are too few to regress on {} control(s)", n, p)
                         : fmt::format("{} draws of the controls are not more than the {} crushes",
                                       m_draws, n);
    else if (!(point.adjusted_r_squared >= settings.min_r_squared))
        fit.reason =
            fmt::format("adjusted R^2 = {:.2f} is below monte_carlo.control_min_r2 = {:.2f}",
                        point.adjusted_r_squared, settings.min_r_squared);
    fit.used = fit.reason.empty();
    fit.controlled = fit.used ? from_moments(point.mean_cv, point.sd_cv) : fit.plain;

    // Bootstrap: the crushes and the draws are independent samples and are resampled apart.
    SplitMix64 rng(settings.seed);
    std::vector<double> pm, ps, cm, cs;
    std::vector<std::size_t> rp(n), rd(m_draws);
    for (int r = 0; r < settings.resamples; ++r) {
        for (auto& k : rp) k = rng.below(n);
        if (fit.used)
            for (auto& k : rd) k = rng.below(m_draws);
        const Estimate e = fit.used ? estimate(y, xc, xd, rp, rd, settings.controls, true)
                                    : estimate(y, xc, xc, rp, rp, settings.controls, true);
        double m = kNaN, sc = kNaN;
        moment_weibull(e.mean_plain, e.sd_plain, m, sc);
        if (std::isfinite(m)) {
            pm.push_back(m);
            ps.push_back(sc);
        }
        if (fit.used) {
            moment_weibull(e.mean_cv, e.sd_cv, m, sc);
            if (std::isfinite(m)) {
                cm.push_back(m);
                cs.push_back(sc);
            }
        }
    }
    if (!pm.empty()) {
        fit.plain.weibull_modulus_interval = percentile_interval(pm, settings.confidence);
        fit.plain.characteristic_strength_interval = percentile_interval(ps, settings.confidence);
    }
    if (!fit.used) {
        fit.controlled = fit.plain;
    } else if (!cm.empty()) {
        fit.controlled.weibull_modulus_interval = percentile_interval(cm, settings.confidence);
        fit.controlled.characteristic_strength_interval =
            percentile_interval(cs, settings.confidence);
        auto ratio = [](const ConfidenceInterval& a, const ConfidenceInterval& b) {
            return b.width() > 0 ? (a.width() / b.width()) * (a.width() / b.width()) : kNaN;
        };
        fit.strength_equivalent_crushes = ratio(fit.plain.characteristic_strength_interval,
                                                fit.controlled.characteristic_strength_interval);
        fit.modulus_equivalent_crushes =
            ratio(fit.plain.weibull_modulus_interval, fit.controlled.weibull_modulus_interval);
    }
    return fit;
}

MeanEstimate control_variate_mean(std::span<const double> y,
                                  const std::vector<std::vector<double>>& x,
                                  const std::vector<std::vector<double>>& draws, double confidence,
                                  double min_adjusted_r_squared) {
    const std::size_t n = y.size(), m_draws = draws.size();
    if (n < 2 || x.size() != n)
        throw std::invalid_argument(fmt::format(
            "control_variate_mean: needs n >= 2 values and one row of controls each, got {} and {}",
            n, x.size()));
    if (!(confidence > 0 && confidence < 1))
        throw std::invalid_argument("control_variate_mean: confidence must lie in (0, 1)");
    const std::size_t p = x[0].size();
    if (p == 0) throw std::invalid_argument("control_variate_mean: no control");
    auto check = [&](const std::vector<std::vector<double>>& rows, const char* what) {
        for (std::size_t r = 0; r < rows.size(); ++r) {
            if (rows[r].size() != p)
                throw std::invalid_argument(
                    fmt::format("control_variate_mean: {} row {} has {} controls, not {}", what, r,
                                rows[r].size(), p));
            for (double v : rows[r])
                if (!std::isfinite(v))
                    throw std::invalid_argument(fmt::format(
                        "control_variate_mean: {} row {} holds a non-finite control", what, r));
        }
    };
    check(x, "sample");
    check(draws, "draw");
    for (double v : y)
        if (!std::isfinite(v))
            throw std::invalid_argument("control_variate_mean: a value is not finite");

    MeanEstimate e;
    e.samples = static_cast<int>(n);
    e.draws = static_cast<int>(m_draws);
    double ybar = 0, tss = 0;
    for (double v : y) ybar += v;
    ybar /= static_cast<double>(n);
    for (double v : y) tss += (v - ybar) * (v - ybar);
    const double t_plain = student_t_quantile(0.5 * (1 + confidence), static_cast<int>(n) - 1);
    const double half_plain = t_plain * std::sqrt(tss / static_cast<double>(n - 1) / n);
    e.plain = e.value = ybar;
    e.plain_interval = e.interval = {ybar - half_plain, ybar + half_plain};
    if (n < p + 3) {
        e.reason = fmt::format("{} samples are too few to regress on {} control(s)", n, p);
        return e;
    }
    if (m_draws <= n) {
        e.reason = fmt::format("{} draws are not more than the {} samples", m_draws, n);
        return e;
    }
    if (!(tss > 0)) {
        e.reason = "the values do not vary";
        return e;
    }
    std::vector<int> cols(p);
    for (std::size_t j = 0; j < p; ++j) cols[j] = static_cast<int>(j);
    std::vector<std::size_t> rows_n(n), rows_m(m_draws);
    for (std::size_t k = 0; k < n; ++k) rows_n[k] = k;
    for (std::size_t k = 0; k < m_draws; ++k) rows_m[k] = k;
    Eigen::VectorXd xbar_n, xbar_m;
    Eigen::MatrixXd s_n, s_m;
    moments(x, rows_n, cols, xbar_n, s_n);
    moments(draws, rows_m, cols, xbar_m, s_m);
    const auto pp = static_cast<Eigen::Index>(p);
    Eigen::VectorXd sxy = Eigen::VectorXd::Zero(pp), dk(pp);
    for (std::size_t k = 0; k < n; ++k) {
        for (Eigen::Index j = 0; j < pp; ++j) dk[j] = x[k][static_cast<std::size_t>(j)] - xbar_n[j];
        sxy += dk * (y[k] - ybar);
    }
    const Eigen::MatrixXd sxx = s_n * static_cast<double>(n - 1);
    const auto cod = sxx.completeOrthogonalDecomposition();
    const Eigen::VectorXd beta = cod.solve(sxy);
    const Eigen::VectorXd d = xbar_m - xbar_n;
    const double rss = std::max(tss - beta.dot(sxy), 0.0);
    const double dof = static_cast<double>(n - p - 1);
    e.adjusted_r_squared = 1 - (rss / dof) / (tss / static_cast<double>(n - 1));
    if (!beta.allFinite() || cod.rank() < pp) {
        e.reason = "the controls are collinear over the samples";
        return e;
    }
    if (!(e.adjusted_r_squared >= min_adjusted_r_squared)) {
        e.reason = fmt::format("adjusted R^2 = {:.2f} is below {:.2f}", e.adjusted_r_squared,
                               min_adjusted_r_squared);
        return e;
    }
    const double se2 = rss / dof * (1.0 / static_cast<double>(n) + d.dot(cod.solve(d))) +
                       beta.dot(s_m * beta) / static_cast<double>(m_draws);
    const double half =
        student_t_quantile(0.5 * (1 + confidence), static_cast<int>(n - p - 1)) * std::sqrt(se2);
    e.used = true;
    e.value = ybar + beta.dot(d);
    e.interval = {e.value - half, e.value + half};
    return e;
}

}  // namespace rftdem::uq
