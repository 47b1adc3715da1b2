#pragma once
// Internal: the interface every sampling method implements (one file per method,
// registered by one line in method_registry.cpp). Not part of the public API.
#include "field/kernel.hpp"
#include "field/points.hpp"
#include "field/sampler.hpp"

#include <Eigen/Dense>

#include <chrono>
#include <functional>
#include <string>
#include <vector>

namespace rftdem::field::detail {

class SamplerMethod : public GaussianSampler {
  public:
    void draw(std::uint64_t seed, std::uint64_t realization, std::uint64_t property,
              std::span<double> out) const final;
    const SamplerReport& report() const final { return report_; }
    SamplerReport& mutable_report() { return report_; }

    std::size_t size() const { return n_; }
    // Number of i.i.d. standard normals one draw consumes.
    virtual std::size_t latent_size() const = 0;
    // out = L u, the correlated field for the latent vector u.
    virtual void apply(std::span<const double> latent, std::span<double> out) const = 0;
    // Realized covariance columns C[:, j] for j in columns (n x columns.size()).
    virtual Eigen::MatrixXd covariance_columns(std::span<const std::size_t> columns) const = 0;
    // Exact realized variances at every point, if cheap (else return false).
    virtual bool variances(std::span<double> out) const = 0;
    // How many covariance columns to check, given the requested number (cheap methods
    // check more, expensive ones fewer).
    virtual std::size_t error_columns(std::size_t requested) const { return requested; }

  protected:
    explicit SamplerMethod(std::size_t n) : n_(n) {}
    SamplerReport report_;

  private:
    std::size_t n_;
};

// A configuration `auto` may try on a large point set: tried in ascending `rank` (the
// expected cost), with `configure` applied to the study's settings and `label` in the report.
struct AutoCandidate {
    double rank;
    std::string label;
    void (*configure)(SamplerSettings&) = nullptr;
};

// A method as its own file declares it (`<file>_method()`, listed in method_registry.cpp).
struct MethodEntry {
    const char* name;  // the study's field.method
    std::unique_ptr<SamplerMethod> (*make)(const PointSet&, const Kernel&, const SamplerSettings&);
    // What `auto` should try with this method above its dense limit (none: never).
    std::vector<AutoCandidate> (*auto_candidates)(const PointSet&, const Kernel&);
};

// The registered methods, in the order of the schema's choices.
const std::vector<MethodEntry>& methods();
// The method `name` built on the points, without the shared error measurement;
// throws std::invalid_argument naming the known methods.
std::unique_ptr<SamplerMethod> make_method(const std::string& name, const PointSet& points,
                                           const Kernel& kernel, const SamplerSettings& settings);

// Fills report's error fields by comparing the realized covariance with the kernel:
// variances at every point (or at the checked columns if the method cannot give them
// all), correlations on settings.error_columns columns (random points plus the points
// nearest the bounding box corners, where truncated expansions are worst).
void measure_errors(SamplerMethod& method, const PointSet& points, const Kernel& kernel,
                    const SamplerSettings& settings, std::size_t columns);

// The points nearest to the 8 corners of the bounding box, then random distinct points,
// `count` in all (or n if fewer), sorted ascending.
std::vector<std::size_t> probe_points(const PointSet& points, std::size_t count,
                                      std::uint64_t seed);

double seconds_since(const std::chrono::steady_clock::time_point& start);

}  // namespace rftdem::field::detail
