// The field-to-bond mapping (docs/model.md 4), against a hand computation: a stand-in sampler
// whose "field" is a known value per ball and property, four balls, three bonds.
#include <catch2/catch.hpp>

#include <cmath>
#include <numbers>
#include <span>
#include <vector>

#include "uq/run/scene.hpp"
#include "uq/study/study.hpp"

using namespace rftdem;

namespace {

// N(point, property) = 0.5 * (point - 1.5) + property: distinct per ball and per stream.
class KnownField : public field::GaussianSampler {
  public:
    explicit KnownField(std::size_t n) { report_.n = n; }
    void draw(std::uint64_t, std::uint64_t, std::uint64_t property,
              std::span<double> out) const override {
        for (std::size_t i = 0; i < out.size(); ++i)
            out[i] = 0.5 * (static_cast<double>(i) - 1.5) + static_cast<double>(property);
    }
    const field::SamplerReport& report() const override { return report_; }

  private:
    field::SamplerReport report_;
};

// Balls 0-3 of the "specimen" are mother-cube balls 3, 2, 1, 0 (the mapping goes through
// mother_index); bonds 0-1, 1-2, 2-3.
dem::Specimen four_balls() {
    dem::Specimen s;
    s.diameter_m = 1e-3;
    s.mother_index = {3, 2, 1, 0};
    s.x = {0, 1, 2, 3};
    s.y = s.z = {0, 0, 0, 0};
    s.radius = {0.5, 0.5, 0.5, 0.5};
    s.bond_a = {0, 1, 2};
    s.bond_b = {1, 2, 3};
    return s;
}

// The lognormal coefficient of docs/model.md 4 for standard-normal value n.
double coefficient(double cov, double n) {
    const double sl = std::sqrt(std::log(1 + cov * cov));
    return std::exp(-0.5 * sl * sl + sl * n);
}

double normal_at(int ball, int property) {  // the stand-in's value at a specimen ball
    const int mother = 3 - ball;
    return 0.5 * (mother - 1.5) + property;
}

}  // namespace

TEST_CASE("the field scales the listed properties by the bonds' mean coefficient",
          "[uq][mapping]") {
    const uq::Study study = uq::parse_study(
        "[field]\ncov = 0.5\nproperties = [\"tensile_strength\", \"cohesion\"]\n", "t.toml");
    const KnownField f(4);
    const auto sp = four_balls();
    uq::FieldSummary summary;
    std::vector<double> balls, bonds;
    const auto p = uq::realization_properties(study, sp, &f, 1, 0, summary, &balls, &bonds);
    for (int b = 0; b < 3; ++b) {
        INFO("bond " << b);
        const double expected =
            0.5 * (coefficient(0.5, normal_at(b, 0)) + coefficient(0.5, normal_at(b + 1, 0)));
        CHECK(bonds[b] == Approx(expected).epsilon(1e-14));
        CHECK(p.tensile_strength_pa[b] ==
              Approx(study.bond.tensile_strength_pa * expected).epsilon(1e-14));
        CHECK(p.cohesion_pa[b] == Approx(study.bond.cohesion_pa * expected).epsilon(1e-14));
        // not listed: uniform
        CHECK(p.modulus_pa[b] == study.bond.modulus_pa);
        CHECK(p.friction_angle_rad[b] ==
              Approx(study.bond.friction_angle_deg * std::numbers::pi / 180));
    }
    for (int i = 0; i < 4; ++i)
        CHECK(balls[i] == Approx(coefficient(0.5, normal_at(i, 0))).epsilon(1e-14));
    // The summary is over the specimen's balls: two of the four coefficients are <= 1.
    CHECK(summary.weak_count == 2);
    CHECK(summary.min == Approx(coefficient(0.5, normal_at(3, 0))));
    CHECK(summary.max == Approx(coefficient(0.5, normal_at(0, 0))));
}

TEST_CASE("by default one field drives all four bond properties", "[uq][mapping]") {
    // docs/model.md 4 and docs/readings.md: the source study's model, each property its mean x
    // the bond's coefficient from one shared field (the friction angle below its cap here).
    const uq::Study study = uq::parse_study("[field]\ncov = 0.5\n", "t.toml");
    const KnownField f(4);
    const auto sp = four_balls();
    uq::FieldSummary summary;
    std::vector<double> balls, bonds;
    const auto p = uq::realization_properties(study, sp, &f, 1, 0, summary, &balls, &bonds);
    const double phi = study.bond.friction_angle_deg * std::numbers::pi / 180;
    for (int b = 0; b < 3; ++b) {
        INFO("bond " << b);
        CHECK(p.modulus_pa[b] == Approx(study.bond.modulus_pa * bonds[b]).epsilon(1e-14));
        CHECK(p.tensile_strength_pa[b] ==
              Approx(study.bond.tensile_strength_pa * bonds[b]).epsilon(1e-14));
        CHECK(p.cohesion_pa[b] == Approx(study.bond.cohesion_pa * bonds[b]).epsilon(1e-14));
        if (phi * bonds[b] < study.field.friction_angle_max_deg * std::numbers::pi / 180)
            CHECK(p.friction_angle_rad[b] == Approx(phi * bonds[b]).epsilon(1e-14));
    }
}

TEST_CASE("independent fields give each property its own stream", "[uq][mapping]") {
    const uq::Study study = uq::parse_study(
        "[field]\ncov = 0.5\nindependent = true\nproperties = [\"modulus\", \"cohesion\"]\n",
        "t.toml");
    const KnownField f(4);
    uq::FieldSummary summary;
    const auto p = uq::realization_properties(study, four_balls(), &f, 1, 0, summary);
    auto bond_coef = [](int b, int stream) {
        return 0.5 * (coefficient(0.5, normal_at(b, stream)) +
                      coefficient(0.5, normal_at(b + 1, stream)));
    };
    for (int b = 0; b < 3; ++b) {
        // streams in the order modulus, tensile strength, cohesion, friction angle: 0 and 2
        CHECK(p.modulus_pa[b] == Approx(study.bond.modulus_pa * bond_coef(b, 0)).epsilon(1e-14));
        CHECK(p.cohesion_pa[b] == Approx(study.bond.cohesion_pa * bond_coef(b, 2)).epsilon(1e-14));
        CHECK(p.tensile_strength_pa[b] == study.bond.tensile_strength_pa);
    }
}

TEST_CASE("the harmonic bond average and the friction cap", "[uq][mapping]") {
    const uq::Study study = uq::parse_study(
        "[bond]\nfriction_angle_deg = 75.0\n[field]\ncov = 0.5\n"
        "bond_averaging = \"harmonic\"\nproperties = [\"friction_angle\"]\n",
        "t.toml");
    const KnownField f(4);
    uq::FieldSummary summary;
    std::vector<double> bonds;
    const auto p =
        uq::realization_properties(study, four_balls(), &f, 1, 0, summary, nullptr, &bonds);
    int capped = 0;
    for (int b = 0; b < 3; ++b) {
        const double ca = coefficient(0.5, normal_at(b, 0)),
                     cb = coefficient(0.5, normal_at(b + 1, 0));
        CHECK(bonds[b] == Approx(2 / (1 / ca + 1 / cb)).epsilon(1e-14));
        const double raw = 75.0 * bonds[b];
        const double expected = std::min(raw, study.field.friction_angle_max_deg);
        capped += raw > study.field.friction_angle_max_deg;
        CHECK(p.friction_angle_rad[b] * 180 / std::numbers::pi == Approx(expected).epsilon(1e-12));
    }
    // Harmonic bond coefficients 1.125, 0.888, 0.701: bond 0 at 75 x 1.125 = 84.4 deg is capped.
    CHECK(capped == 1);
    CHECK(summary.bounded_friction_bonds == static_cast<std::uint64_t>(capped));
}

TEST_CASE("COV 0 is the homogeneous particle: no field, every coefficient exactly 1",
          "[uq][mapping]") {
    const uq::Study study = uq::parse_study("[field]\ncov = 0.0\n", "t.toml");
    uq::FieldSummary summary;
    std::vector<double> bonds;
    const auto p =
        uq::realization_properties(study, four_balls(), nullptr, 1, 0, summary, nullptr, &bonds);
    CHECK(bonds == std::vector<double>(3, 1.0));
    CHECK(p.tensile_strength_pa == std::vector<double>(3, study.bond.tensile_strength_pa));
    CHECK(summary.weak_count == 4);
}
