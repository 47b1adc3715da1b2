#pragma once
#include <cstdint>
#include <stdexcept>
#include <string>

namespace rftdem::dem {

// Thrown when a run goes unstable (NaN, a ball moving a large part of its radius in
// one step, kinetic energy above the work put in). Never returned as a number.
class InstabilityError : public std::runtime_error {
  public:
    InstabilityError(std::int64_t step, const std::string& cause)
        : std::runtime_error("DEM run unstable at step " + std::to_string(step) + ": " + cause),
          step_(step) {}
    std::int64_t step() const { return step_; }

  private:
    std::int64_t step_;
};

}  // namespace rftdem::dem
