#pragma once
// Our own counter-seeded generator: a field depends only on (seed, stream ids), never on
// the standard library's distributions, the thread count or the order of completion.
#include <cstdint>
#include <span>

namespace rftdem::field {

// xoshiro256** (Blackman & Vigna) seeded by SplitMix64 from a hash of (seed, stream_a,
// stream_b). Streams with different ids are statistically independent for practical
// purposes (the 256-bit states are decorrelated by the 64-bit finaliser chain).
class RandomStream {
  public:
    RandomStream(std::uint64_t seed, std::uint64_t stream_a, std::uint64_t stream_b = 0);
    std::uint64_t next_u64();
    // Uniform on the open interval (0, 1): never returns 0 or 1 (safe for log).
    double uniform();
    // Standard normal by Marsaglia's polar method (uses only sqrt and log).
    double normal();
    void fill_normal(std::span<double> out);

  private:
    std::uint64_t state_[4];
    double spare_normal_ = 0;
    bool has_spare_ = false;
};

}  // namespace rftdem::field
