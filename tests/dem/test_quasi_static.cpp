// Verification 7 (issue 3, slow): the homogeneous 1.18 mm crush is quasi-static at
// the default plate velocity: halving it changes sigma by less than 2 %.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdlib>

#include "dem/crush.hpp"
#include "dem/packing.hpp"

using namespace rftdem::dem;

TEST_CASE("1.18 mm crush: halving the default plate velocity changes sigma by < 2 %", "[dem][slow]") {
  const char* env = std::getenv("RFTDEM_PACKING_CACHE");
  const Packing packing = load_or_build_packing(PackingParams{}, env ? env : "packing-cache");
  const Specimen sp = carve(packing, 1.18e-3, 0.05);
  const BondProperties bp = BondProperties::uniform(sp.bond_count());
  CrushSettings cs;
  const CrushResult fast = crush(sp, Material{}, bp, cs);
  cs.plate_velocity_m_per_s *= 0.5;
  const CrushResult slow = crush(sp, Material{}, bp, cs);
  REQUIRE(fast.failed_by_drop);
  REQUIRE(slow.failed_by_drop);
  // MODEL.md 5 / issue 3: the quasi-static tolerance is 2 % of sigma
  CHECK(std::abs(fast.crushing_strength_mpa - slow.crushing_strength_mpa) < 0.02 * slow.crushing_strength_mpa);
}
