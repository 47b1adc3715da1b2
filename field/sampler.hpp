#pragma once
// Standard-normal correlated fields on point sets. The expensive part (factor or
// eigenbasis) is computed once by make_sampler; every draw is a product with a fresh
// standard-normal vector from RandomStream(seed, realization, property).
#include "field/defaults.hpp"
#include "field/kernel.hpp"
#include "field/points.hpp"

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <span>
#include <string>
#include <vector>

namespace rftdem::field {

struct SamplerSettings {
    // auto | cholesky | kl | kl_tensor | vecchia  (see sampler_names()).
    std::string method = defaults::method;
    double variance_error = defaults::variance_error;                      // target: mean
    double pointwise_variance_error = defaults::pointwise_variance_error;  // target: worst point
    double correlation_error = defaults::correlation_error;                // auto's target
    // KL methods: rescale each point's field to unit variance (removes the pointwise
    // variance error of truncation exactly; the correlation error is measured and reported).
    bool normalize_variance = false;
    int kl_modes = 0;            // > 0: keep exactly this many KL modes instead of the error target
    int vecchia_neighbours = 0;  // 0 = default (40)
    bool measure_errors = true;  // compute the report's covariance errors (costs extra setup)
    std::size_t error_columns = 64;  // covariance columns checked against the exact kernel
    std::uint64_t error_seed = 12345;
};

struct SamplerReport {
    std::string method, reason;
    bool met_targets = true;  // false only when auto found no method meeting the targets (it then
                              // returns the best)
    std::size_t n = 0;
    int modes = 0;                 // KL modes kept (kl, kl_tensor)
    int neighbours = 0;            // vecchia conditioning set size
    double jitter = 0;             // diagonal added for the factorisation (cholesky)
    double captured_variance = 0;  // KL: sum of kept eigenvalues / trace
    double mean_variance_error = 0, max_pointwise_variance_error = 0, max_correlation_error = 0;
    // Number of points whose variance error was evaluated exactly (n unless sampled) and
    // number of covariance entries compared with the exact kernel for the correlation error.
    std::size_t variance_points = 0, correlation_entries = 0;
    double setup_seconds = 0;  // factor / eigenbasis (excludes the error measurement)
    double error_seconds = 0;  // measuring the errors above
    double draw_seconds = 0;   // one draw, timed once at setup (draws cost the same every time)
    double total_seconds =
        0;  // all of make_sampler: auto's rejected candidates and the error checks included
    std::size_t memory_bytes = 0;  // stored factor / basis
    std::string summary() const;
};

class GaussianSampler {
  public:
    virtual ~GaussianSampler() = default;
    // Standard-normal correlated field at the points; deterministic in (seed, realization,
    // property) only. out.size() must equal the number of points. Thread-safe (const).
    virtual void draw(std::uint64_t seed, std::uint64_t realization, std::uint64_t property,
                      std::span<double> out) const = 0;
    virtual const SamplerReport& report() const = 0;
};

// auto: n <= 4000 -> cholesky (exact, < ~2 s); otherwise it builds the candidates in
// order of expected cost (kl_tensor for a separable kernel, then vecchia with 40 and
// with 80 neighbours, then kl for small n), measures each one's errors against the
// kernel, and keeps the first that meets variance_error, pointwise_variance_error and
// correlation_error; report().reason says what was chosen and why the others were not.
// Throws std::invalid_argument (unknown method, empty point set, bad settings) or
// std::runtime_error (a factorisation that cannot be made to succeed).
std::unique_ptr<GaussianSampler> make_sampler(const PointSet& points, const KernelSpec& kernel,
                                              const SamplerSettings& settings);
std::vector<std::string> sampler_names();  // including "auto"

// Exact correlation matrix of the points (n x n, row-major), for tests and small n only.
std::vector<double> correlation_matrix(const PointSet& points, const Kernel& kernel);

}  // namespace rftdem::field
