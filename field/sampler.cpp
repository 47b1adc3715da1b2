// make_sampler: `auto`, and the shared error measurement every method reports (the methods
// are listed in method_registry.cpp).
#include "field/random.hpp"
#include "field/sampler_method.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numeric>
#include <stdexcept>

namespace rftdem::field {
namespace detail {

double seconds_since(const std::chrono::steady_clock::time_point& start) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

void SamplerMethod::draw(std::uint64_t seed, std::uint64_t realization, std::uint64_t property,
                         std::span<double> out) const {
    if (out.size() != n_)
        throw std::invalid_argument("draw: output has " + std::to_string(out.size()) +
                                    " values for " + std::to_string(n_) + " points");
    RandomStream stream(seed, realization, property);
    std::vector<double> latent(latent_size());
    stream.fill_normal(latent);
    apply(latent, out);
}

std::vector<std::size_t> probe_points(const PointSet& points, std::size_t count,
                                      std::uint64_t seed) {
    const std::size_t n = points.size();
    if (count >= n) {
        std::vector<std::size_t> all(n);
        std::iota(all.begin(), all.end(), std::size_t{0});
        return all;
    }
    std::vector<char> chosen(n, 0);
    std::vector<std::size_t> picked;
    const BoundingBox box = bounding_box(points);
    for (int corner = 0; corner < 8 && picked.size() < count; ++corner) {
        const double cx = (corner & 1) ? box.hi[0] : box.lo[0];
        const double cy = (corner & 2) ? box.hi[1] : box.lo[1];
        const double cz = (corner & 4) ? box.hi[2] : box.lo[2];
        std::size_t best = 0;
        double best_d2 = std::numeric_limits<double>::infinity();
        for (std::size_t i = 0; i < n; ++i) {
            const double dx = points.x[i] - cx, dy = points.y[i] - cy, dz = points.z[i] - cz;
            const double d2 = dx * dx + dy * dy + dz * dz;
            if (d2 < best_d2) best_d2 = d2, best = i;
        }
        if (!chosen[best]) chosen[best] = 1, picked.push_back(best);
    }
    RandomStream stream(seed, 0x70726f6265ull);  // "probe"
    while (picked.size() < count) {
        const std::size_t i = static_cast<std::size_t>(stream.next_u64() % n);
        if (!chosen[i]) chosen[i] = 1, picked.push_back(i);
    }
    std::sort(picked.begin(), picked.end());
    return picked;
}

void measure_errors(SamplerMethod& method, const PointSet& points, const Kernel& kernel,
                    const SamplerSettings& settings, std::size_t columns) {
    const auto start = std::chrono::steady_clock::now();
    SamplerReport& r = method.mutable_report();
    const std::size_t n = points.size();
    const std::vector<std::size_t> probes =
        probe_points(points, std::max<std::size_t>(columns, 1), settings.error_seed);
    const Eigen::MatrixXd cov = method.covariance_columns(probes);
    double max_corr = 0;
    for (std::size_t c = 0; c < probes.size(); ++c) {
        const std::size_t j = probes[c];
        for (std::size_t i = 0; i < n; ++i) {
            const double exact =
                i == j ? 1.0
                       : kernel.correlation(points.x[i] - points.x[j], points.y[i] - points.y[j],
                                            points.z[i] - points.z[j]);
            if (i != j) max_corr = std::max(max_corr, std::abs(cov(i, c) - exact));
        }
    }
    std::vector<double> var(n);
    double sum = 0, worst = 0;
    if (method.variances(var)) {
        for (double v : var) sum += std::abs(1.0 - v), worst = std::max(worst, std::abs(1.0 - v));
        r.mean_variance_error = sum / static_cast<double>(n);
        r.variance_points = n;
    } else {
        for (std::size_t c = 0; c < probes.size(); ++c) {
            const double e = std::abs(1.0 - cov(probes[c], c));
            sum += e, worst = std::max(worst, e);
        }
        r.mean_variance_error = sum / static_cast<double>(probes.size());
        r.variance_points = probes.size();
    }
    r.max_pointwise_variance_error = worst;
    r.max_correlation_error = max_corr;
    r.correlation_entries = probes.size() * (n - 1);
    r.error_seconds = seconds_since(start);
}

}  // namespace detail

std::string SamplerReport::summary() const {
    char buf[512];
    std::snprintf(
        buf, sizeof buf,
        "%s n=%zu modes=%d neighbours=%d jitter=%.1e var_err mean=%.2e max=%.2e (over %zu points) "
        "corr_err max=%.2e setup=%.3fs draw=%.4fs errors=%.3fs total=%.3fs memory=%.1fMiB",
        method.c_str(), n, modes, neighbours, jitter, mean_variance_error,
        max_pointwise_variance_error, variance_points, max_correlation_error, setup_seconds,
        draw_seconds, error_seconds, total_seconds,
        static_cast<double>(memory_bytes) / (1024.0 * 1024.0));
    return std::string(buf) + " [" + reason + "]";
}

std::vector<std::string> sampler_names() {
    std::vector<std::string> names{"auto"};
    for (const auto& m : detail::methods()) names.emplace_back(m.name);
    return names;
}

std::vector<double> correlation_matrix(const PointSet& p, const Kernel& kernel) {
    const std::size_t n = p.size();
    std::vector<double> c(n * n);
    for (std::size_t i = 0; i < n; ++i)
        for (std::size_t j = 0; j < n; ++j)
            c[i * n + j] =
                i == j ? 1.0
                       : kernel.correlation(p.x[i] - p.x[j], p.y[i] - p.y[j], p.z[i] - p.z[j]);
    return c;
}

namespace {
void validate(const PointSet& points, const SamplerSettings& s) {
    if (points.size() == 0) throw std::invalid_argument("make_sampler: empty point set");
    if (points.y.size() != points.size() || points.z.size() != points.size())
        throw std::invalid_argument("make_sampler: x, y, z of the point set differ in length");
    for (std::size_t i = 0; i < points.size(); ++i)
        if (!std::isfinite(points.x[i]) || !std::isfinite(points.y[i]) ||
            !std::isfinite(points.z[i]))
            throw std::invalid_argument("make_sampler: point " + std::to_string(i) +
                                        " has a non-finite coordinate");
    if (!(s.variance_error > 0 && s.variance_error < 1))
        throw std::invalid_argument("make_sampler: variance_error = " +
                                    std::to_string(s.variance_error) + " must lie in (0, 1)");
    if (!(s.pointwise_variance_error > 0 && s.pointwise_variance_error < 1))
        throw std::invalid_argument("make_sampler: pointwise_variance_error = " +
                                    std::to_string(s.pointwise_variance_error) +
                                    " must lie in (0, 1)");
    if (!(s.correlation_error > 0 && s.correlation_error <= 1))
        throw std::invalid_argument("make_sampler: correlation_error = " +
                                    std::to_string(s.correlation_error) + " must lie in (0, 1]");
    if (s.kl_modes < 0) throw std::invalid_argument("make_sampler: kl_modes must be >= 0");
    if (s.vecchia_neighbours < 0)
        throw std::invalid_argument("make_sampler: vecchia_neighbours must be >= 0");
}

std::unique_ptr<detail::SamplerMethod> build(const std::string& name, const PointSet& points,
                                             const Kernel& kernel,
                                             const SamplerSettings& settings) {
    auto method = detail::make_method(name, points, kernel, settings);
    method->mutable_report().n = points.size();
    {
        std::vector<double> field(points.size());
        const auto start = std::chrono::steady_clock::now();
        method->draw(0, 0, 0, field);
        method->mutable_report().draw_seconds = detail::seconds_since(start);
    }
    if (settings.measure_errors)
        detail::measure_errors(*method, points, kernel, settings,
                               method->error_columns(settings.error_columns));
    return method;
}

constexpr std::size_t kAutoDenseLimit = 4000;  // dense Cholesky: < ~2 s and 128 MiB

std::string format_errors(const SamplerReport& r) {
    char buf[200];
    std::snprintf(buf, sizeof buf,
                  "variance error mean %.1e / worst %.1e, correlation error %.1e, setup %.2f s",
                  r.mean_variance_error, r.max_pointwise_variance_error, r.max_correlation_error,
                  r.setup_seconds);
    return buf;
}

std::unique_ptr<detail::SamplerMethod> choose_auto(const PointSet& points, const Kernel& kernel,
                                                   const SamplerSettings& settings) {
    SamplerSettings s = settings;
    s.measure_errors = true;  // auto decides on measured errors
    const std::size_t n = points.size();
    if (n <= kAutoDenseLimit) {
        auto method = build("cholesky", points, kernel, s);
        method->mutable_report().reason =
            "auto: n = " + std::to_string(n) + " <= " + std::to_string(kAutoDenseLimit) +
            ": Cholesky is exact and cheap; " + method->report().reason;
        return method;
    }
    // Every method's own candidates, in order of expected cost.
    struct Candidate {
        const char* method;
        detail::AutoCandidate c;
    };
    std::vector<Candidate> candidates;
    for (const auto& m : detail::methods())
        for (auto& c : m.auto_candidates(points, kernel)) candidates.push_back({m.name, c});
    std::stable_sort(candidates.begin(), candidates.end(),
                     [](const Candidate& x, const Candidate& y) { return x.c.rank < y.c.rank; });
    auto meets = [&](const SamplerReport& r) {
        return r.mean_variance_error <= s.variance_error &&
               r.max_pointwise_variance_error <= s.pointwise_variance_error &&
               r.max_correlation_error <= s.correlation_error;
    };
    auto excess = [&](const SamplerReport& r) {
        return std::max({r.mean_variance_error / s.variance_error,
                         r.max_pointwise_variance_error / s.pointwise_variance_error,
                         r.max_correlation_error / s.correlation_error});
    };
    std::string rejected;
    std::unique_ptr<detail::SamplerMethod> best;
    for (const Candidate& candidate : candidates) {
        SamplerSettings cs = s;
        if (candidate.c.configure) candidate.c.configure(cs);
        const std::string& label = candidate.c.label;
        try {
            auto method = build(candidate.method, points, kernel, cs);
            if (meets(method->report())) {
                method->mutable_report().reason =
                    "auto: " + label + " meets the targets (" + format_errors(method->report()) +
                    ")" + (rejected.empty() ? "" : "; rejected: " + rejected) + "; " +
                    method->report().reason;
                return method;
            }
            rejected += (rejected.empty() ? "" : "; ") + label + " misses (" +
                        format_errors(method->report()) + ")";
            if (!best || excess(method->report()) < excess(best->report()))
                best = std::move(method);
        } catch (const std::runtime_error& e) {
            rejected += (rejected.empty() ? "" : "; ") + label + ": " + e.what();
        }
    }
    if (!best) throw std::runtime_error("auto: no field method succeeded: " + rejected);
    best->mutable_report().met_targets = false;
    best->mutable_report().reason = "auto: NO method met the targets; returning the closest, " +
                                    best->report().method + "; tried: " + rejected + "; " +
                                    best->report().reason;
    return best;
}
}  // namespace

std::unique_ptr<GaussianSampler> make_sampler(const PointSet& points, const KernelSpec& spec,
                                              const SamplerSettings& settings) {
    const auto start = std::chrono::steady_clock::now();
    validate(points, settings);
    const auto kernel = make_kernel(spec);
    auto method = settings.method == "auto" ? choose_auto(points, *kernel, settings)
                                            : build(settings.method, points, *kernel, settings);
    method->mutable_report().total_seconds = detail::seconds_since(start);
    return method;
}

}  // namespace rftdem::field
