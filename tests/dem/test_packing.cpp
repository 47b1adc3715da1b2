// docs/model.md 1.1 acceptance on a small cube (the 28,844-ball cube is the bench's job):
// dense, small overlaps, at rest, seeded and reproducible, cached.
#include <catch2/catch.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "dem/packing.hpp"

using namespace rftdem::dem;

namespace {
PackingParams small_cube(std::uint64_t seed) {
    PackingParams p;
    p.ball_count = 400;
    // same nominal solid fraction as the 2 mm cube with 28,844 balls (0.661)
    p.side_m = 2e-3 * std::cbrt(400.0 / 28844.0);
    p.seed = seed;
    return p;
}
}  // namespace

TEST_CASE("packing: dense with small overlaps at rest and reproducible", "[dem][packing]") {
    const Packing a = build_packing(small_cube(3));
    REQUIRE(a.x.size() == 400);
    // the packing target: solid fraction >= 0.64, mean overlap <= 0.5 % of the mean radius
    CHECK(a.solid_fraction >= 0.64);
    CHECK(a.mean_overlap_ratio <= 0.005);
    CHECK(a.mean_overlap_ratio > 0);  // jammed, not a loose gas
    // a frictionless jammed packing is close to isostatic (6 contacts per ball, fewer with
    // rattlers)
    CHECK(a.coordination_number > 4.5);
    CHECK(a.coordination_number < 7.5);
    CHECK(a.unbalanced_force_ratio < 1e-2);
    for (double r : a.radius) {
        CHECK(r >= 3e-5);
        CHECK(r <= 4e-5);
    }
    const Packing b = build_packing(small_cube(3));
    CHECK(a.x == b.x);  // bit-identical for the same seed
    CHECK(a.z == b.z);
    CHECK(a.radius == b.radius);
    const Packing c = build_packing(small_cube(4));
    CHECK(a.x != c.x);
}

TEST_CASE("packing cache: built once then reloaded identically and rebuilt when unreadable",
          "[dem][packing]") {
    const auto dir = std::filesystem::temp_directory_path() / "rftdem-test-packing-cache";
    std::filesystem::remove_all(dir);
    const PackingParams p = small_cube(5);
    int builds = 0;
    auto log = [&](const std::string& s) {
        if (s.find("packing: cached") == 0) ++builds;
    };
    const Packing a = load_or_build_packing(p, dir, log);
    const Packing b = load_or_build_packing(p, dir, log);
    CHECK(builds == 1);
    CHECK(a.x == b.x);
    CHECK(a.radius == b.radius);
    CHECK(a.solid_fraction == b.solid_fraction);
    // truncate the file: the next call must rebuild, not read garbage
    for (const auto& e : std::filesystem::directory_iterator(dir))
        std::filesystem::resize_file(e.path(), 100);
    const Packing c = load_or_build_packing(p, dir, log);
    CHECK(builds == 2);
    CHECK(c.x == a.x);
    // other parameters: another file
    PackingParams q = p;
    q.seed = 6;
    load_or_build_packing(q, dir, log);
    CHECK(builds == 3);
    std::filesystem::remove_all(dir);
}

TEST_CASE("packing: impossible parameters are refused", "[dem][packing]") {
    PackingParams p;
    p.side_m = 1e-3;  // 28,844 balls cannot fit
    CHECK_THROWS_AS(build_packing(p), std::invalid_argument);
    p = PackingParams{};
    p.radius_min_m = 5e-5;  // min > max
    CHECK_THROWS_AS(build_packing(p), std::invalid_argument);
}
