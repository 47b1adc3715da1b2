// Study files: defaults, round trip, sweeps, and one test per class of input error.
#include <catch2/catch.hpp>

#include <cmath>
#include <filesystem>
#include <algorithm>
#include <fstream>
#include <set>
#include <string>

#include "dem/bond_law.hpp"
#include "uq/study/study.hpp"
#include "calibration/section.hpp"

// [calibration] is declared by calibration/, as the command declares it.
static const bool calibration_declared = (rftdem::calibration::declare_section(), true);

using rftdem::uq::parse_study;
using rftdem::uq::Study;
using rftdem::uq::StudyError;

namespace {

// Parses `text` and returns the error message; fails the test if it parses.
std::string error_of(const std::string& text) {
    try {
        parse_study(text, "bad.toml");
    } catch (const StudyError& e) {
        return e.what();
    }
    FAIL("expected a StudyError for:\n" << text);
    return "";
}

}  // namespace

TEST_CASE("an empty study file gives the parameters of docs/model.md section 6", "[study]") {
    const Study s = parse_study("", "defaults.toml");
    // docs/model.md 6, exactly: these are inputs, not computed values, so equality is exact.
    CHECK(s.bond.modulus_pa == 7.0e8);
    CHECK(s.bond.tensile_strength_pa == 4.5e7);
    CHECK(s.bond.cohesion_pa == 4.5e7);
    CHECK(s.bond.friction_angle_deg == 30.0);
    CHECK(s.bond.stiffness_ratio == 1.0);
    CHECK(s.contact.modulus_pa == 2.0e9);
    CHECK(s.contact.stiffness_ratio == 1.0);
    CHECK(s.contact.friction_coefficient == 0.577);
    CHECK(s.contact.density_kg_m3 == 2650.0);
    CHECK(s.motion.local_damping == 0.5);
    CHECK(s.field.cov == 0.3);
    CHECK(s.field.sof_m[0] == 0.001);
    CHECK(s.field.sof_m[2] == 0.001);
    // docs/model.md 1: the mother cube.
    CHECK(s.specimen.ball_count == 28844);
    CHECK(s.specimen.side_mm == 2.0);
    CHECK(s.specimen.radius_min_mm == 0.03);
    CHECK(s.specimen.radius_max_mm == 0.04);
    CHECK(s.study.name == "defaults");
    CHECK(s.study.output == "defaults.h5");
}

TEST_CASE("a study written out in full parses back to the same text", "[study]") {
    const std::string text = R"(
[study]
seed = 42
[field]
cov = 0.123456789
sof_m = [1e-3, 2e-3, 5e-5]
kernel = "exponential"
properties = ["modulus", "cohesion"]
[specimen]
diameters_mm = [1.0, 1.2, 1.5, 1.8]
[[sweep]]
key = "field.cov"
values = [0.001, 0.3, 1.0]
[[sweep]]
key = "loading.plate_velocity_m_per_s"
values = [0.05, 0.025]
)";
    const Study a = parse_study(text, "a.toml");
    const std::string full = rftdem::uq::to_toml(a);
    const Study b = parse_study(full, "a.toml");
    CHECK(rftdem::uq::to_toml(b) == full);
    // Doubles are written with enough digits to read back bit-identical.
    CHECK(b.field.cov == 0.123456789);
    CHECK(b.field.sof_m[2] == 5e-5);
    CHECK(b.field.kernel == "exponential");
    CHECK(b.sweeps.size() == 2);
    CHECK(b.study.seed == 42);
    // An isotropic SOF is written as one number and reads back exactly.
    const Study d = parse_study(rftdem::uq::to_toml(parse_study("", "d.toml")), "d.toml");
    CHECK(d.field.sof_m == std::array<double, 3>{1e-3, 1e-3, 1e-3});
    CHECK(rftdem::uq::to_toml(d) == rftdem::uq::to_toml(parse_study("", "d.toml")));
}

TEST_CASE("sweeps form a grid, last axis fastest", "[study]") {
    const Study s = parse_study(R"(
[[sweep]]
key = "field.cov"
values = [0.1, 0.3]
[[sweep]]
key = "field.sof_m"
values = [1e-4, 1e-3, 5e-3]
)",
                                "grid.toml");
    const auto points = rftdem::uq::sweep_points(s);
    REQUIRE(points.size() == 6);
    CHECK(points[0].study.field.cov == 0.1);
    CHECK(points[0].study.field.sof_m[1] == 1e-4);
    CHECK(points[2].study.field.sof_m[0] == 5e-3);
    CHECK(points[3].study.field.cov == 0.3);
    CHECK(points[5].label() == "field.cov=0.3, field.sof_m=0.005");
    // No sweep: one base point.
    CHECK(rftdem::uq::sweep_points(parse_study("", "x.toml")).size() == 1);
}

TEST_CASE("unknown keys are named with the line and a suggestion", "[study][errors]") {
    auto msg = error_of("[field]\ncov = 0.3\ncovv = 0.2\n");
    CHECK_THAT(msg, Catch::Contains("bad.toml:3"));
    CHECK_THAT(msg, Catch::Contains("field.covv"));
    CHECK_THAT(msg, Catch::Contains("did you mean 'field.cov'"));

    msg = error_of("[feild]\ncov = 0.3\n");
    CHECK_THAT(msg, Catch::Contains("did you mean 'field'"));

    msg = error_of("cov = 0.3\n");
    CHECK_THAT(msg, Catch::Contains("[field]"));

    msg = error_of("[[sweep]]\nkey = \"field.covariance\"\nvalues = [1]\n");
    CHECK_THAT(msg, Catch::Contains("not a numeric study key"));
}

TEST_CASE("wrong types are refused", "[study][errors]") {
    CHECK_THAT(error_of("[field]\ncov = \"high\"\n"), Catch::Contains("expected a number"));
    CHECK_THAT(error_of("[monte_carlo]\nrealizations = 30.5\n"),
               Catch::Contains("expected an integer"));
    CHECK_THAT(error_of("[field]\nindependent = 1\n"), Catch::Contains("expected true or false"));
    CHECK_THAT(error_of("[specimen]\ndiameters_mm = 1.18\n"), Catch::Contains("expected a list"));
    CHECK_THAT(error_of("[field]\nsof_m = [1e-3, 1e-3]\n"), Catch::Contains("exactly 3"));
    CHECK_THAT(error_of("field = 3\n"), Catch::Contains("expected a table"));
}

TEST_CASE("values out of range are refused", "[study][errors]") {
    auto msg = error_of("[field]\nsof_m = -1e-3\n");
    CHECK_THAT(msg, Catch::Contains("field.sof_m") && Catch::Contains("-0.001") &&
                        Catch::Contains("out of range"));
    CHECK_THAT(error_of("[field]\ncov = -0.1\n"), Catch::Contains("out of range"));
    CHECK_THAT(error_of("[monte_carlo]\nrealizations = 0\n"), Catch::Contains("out of range"));
    CHECK_THAT(error_of("[bond]\nfriction_angle_deg = 90\n"), Catch::Contains("out of range"));
    CHECK_THAT(error_of("[field]\nkernel = \"gausian\"\n"),
               Catch::Contains("did you mean 'gaussian'"));
    CHECK_THAT(error_of("[field]\nproperties = [\"modulus\", \"modulus\"]\n"),
               Catch::Contains("listed twice"));
    // A sweep value is checked like the key itself.
    CHECK_THAT(error_of("[[sweep]]\nkey = \"field.cov\"\nvalues = [0.3, -1]\n"),
               Catch::Contains("out of range"));
}

TEST_CASE("inconsistent combinations are refused", "[study][errors]") {
    CHECK_THAT(error_of("[specimen]\nradius_min_mm = 0.05\n"),
               Catch::Contains("larger than specimen.radius_max_mm"));
    CHECK_THAT(error_of("[specimen]\ndiameters_mm = [1.0, 2.5]\n"),
               Catch::Contains("does not fit in the mother cube") && Catch::Contains("2.5"));
    // 28,844 balls of the default radii fill 0.66 of a 2 mm cube; in a 1.5 mm cube they
    // would need 0.66 * (2/1.5)^3 = 1.57, which no packing can reach.
    CHECK_THAT(error_of("[specimen]\nside_mm = 1.5\ndiameters_mm = [1.0]\n"),
               Catch::Contains("specimen.ball_count"));
    CHECK_THAT(
        error_of(
            "[calibration]\nparameters = [\"bond.modulus_pa\"]\nlower = [1e9]\nupper = [1e8]\n"),
        Catch::Contains("not below calibration.upper"));
    CHECK_THAT(error_of("[calibration]\nparameters = [\"bond.modulus_pa\", \"field.cov\"]\n"),
               Catch::Contains("lower and"));
    CHECK_THAT(error_of("[[sweep]]\nkey = \"field.cov\"\nvalues = []\n"), Catch::Contains("empty"));
}

TEST_CASE("syntax errors and missing files are reported, not crashed on", "[study][errors]") {
    CHECK_THAT(error_of("[field\ncov = 0.3\n"),
               Catch::Contains("bad.toml:1") && Catch::Contains("TOML syntax error"));
    try {
        rftdem::uq::load_study("/nonexistent/study.toml");
        FAIL("expected an error");
    } catch (const StudyError& e) {
        CHECK_THAT(e.what(),
                   Catch::Contains("/nonexistent/study.toml") && Catch::Contains("not found"));
    }
}

namespace {
// Writes `text` to dir/name and returns the path.
std::filesystem::path write_file(const std::filesystem::path& dir, const std::string& name,
                                 const std::string& text) {
    std::filesystem::create_directories(dir);
    const auto p = dir / name;
    std::ofstream(p) << text;
    return p;
}
}  // namespace

TEST_CASE("a study inherits the keys of its base and overrides some", "[study][inheritance]") {
    const auto dir = std::filesystem::temp_directory_path() / "rftdem-test-inheritance";
    std::filesystem::remove_all(dir);
    write_file(dir, "root.toml",
               "[study]\nname = \"root\"\nseed = 5\n[bond]\ncohesion_pa = 9.0e7\n"
               "[[sweep]]\nkey = \"field.cov\"\nvalues = [0.1, 0.2]\n");
    write_file(dir / "sub", "calibrated.toml",
               "[study]\nbase = \"../root.toml\"\n[bond]\nmodulus_pa = 2.0e9\n");
    const auto child =
        write_file(dir / "sub", "child.toml",
                   "[study]\nbase = \"calibrated.toml\"\n[bond]\nmodulus_pa = 3.0e9\n");
    const Study s = rftdem::uq::load_study(child);
    CHECK(s.bond.modulus_pa == 3.0e9);   // the file's own value wins
    CHECK(s.bond.cohesion_pa == 9.0e7);  // two levels up
    CHECK(s.study.seed == 5);
    CHECK(s.study.name == "child");  // identity is not inherited
    CHECK(s.study.output == "child.h5");
    CHECK(s.sweeps.size() == 1);  // inherited: the file has none of its own
    REQUIRE(s.bases.size() == 2);
    CHECK(s.bases[0].filename() == "calibrated.toml");
    CHECK(s.bases[1].filename() == "root.toml");
    // The merged study is complete: written out it needs no base and parses to the same text.
    const std::string text = rftdem::uq::to_toml(s);
    CHECK(text.find("base = \"\"") != std::string::npos);
    CHECK(rftdem::uq::to_toml(parse_study(text, dir / "sub" / "child.toml")) == text);

    // A file with sweeps of its own replaces the base's.
    const auto own = write_file(
        dir / "sub", "own.toml",
        "[study]\nbase = \"calibrated.toml\"\n[[sweep]]\nkey = \"field.sof_m\"\nvalues = [1e-4]\n");
    const Study o = rftdem::uq::load_study(own);
    REQUIRE(o.sweeps.size() == 1);
    CHECK(o.sweeps[0].key == "field.sof_m");
    std::filesystem::remove_all(dir);
}

TEST_CASE("a missing base, a cycle and a bad key in a base are clear errors",
          "[study][inheritance][errors]") {
    const auto dir = std::filesystem::temp_directory_path() / "rftdem-test-inheritance-errors";
    std::filesystem::remove_all(dir);
    auto message = [](const std::filesystem::path& p) -> std::string {
        try {
            rftdem::uq::load_study(p);
        } catch (const StudyError& e) {
            return e.what();
        }
        return "";
    };
    const auto missing = write_file(dir, "missing.toml", "[study]\nbase = \"nowhere.toml\"\n");
    CHECK_THAT(message(missing),
               Catch::Contains("missing.toml:2") && Catch::Contains("study.base") &&
                   Catch::Contains("nowhere.toml") && Catch::Contains("not found"));
    write_file(dir, "a.toml", "[study]\nbase = \"b.toml\"\n");
    const auto b = write_file(dir, "b.toml", "[study]\nbase = \"a.toml\"\n");
    CHECK_THAT(message(b), Catch::Contains("inheritance cycle") &&
                               Catch::Contains("b.toml -> a.toml -> b.toml"));
    const auto self = write_file(dir, "self.toml", "[study]\nbase = \"self.toml\"\n");
    CHECK_THAT(message(self), Catch::Contains("inheritance cycle"));
    write_file(dir, "typo.toml", "[bond]\ncohesoin_pa = 1.0\n");
    const auto child = write_file(dir, "child.toml", "[study]\nbase = \"typo.toml\"\n");
    CHECK_THAT(message(child), Catch::Contains("typo.toml:2") &&
                                   Catch::Contains("bond.cohesoin_pa") &&
                                   Catch::Contains("did you mean 'bond.cohesion_pa'"));
    std::filesystem::remove_all(dir);
}

TEST_CASE("every combination of the sweep grid is validated, and specimen keys are not swept",
          "[study][errors]") {
    // Each axis alone passes against the file's values (0.01 <= 0.05, 0.02 >= 0.01); together
    // the pair (0.04, 0.02) breaks the rule that the worst point cannot beat the mean.
    CHECK_THAT(
        error_of("[field]\nvariance_error = 0.01\npointwise_variance_error = 0.05\n"
                 "[[sweep]]\nkey = \"field.variance_error\"\nvalues = [0.01, 0.04]\n"
                 "[[sweep]]\nkey = \"field.pointwise_variance_error\"\nvalues = [0.02, 0.05]\n"),
        Catch::Contains("field.pointwise_variance_error") && Catch::Contains("sweep point"));
    CHECK_THAT(error_of("[[sweep]]\nkey = \"specimen.radius_min_mm\"\nvalues = [0.03, 0.035]\n"
                        "[[sweep]]\nkey = \"specimen.radius_max_mm\"\nvalues = [0.032, 0.04]\n"),
               Catch::Contains("specimen key cannot be swept"));
    CHECK_THAT(error_of("[[sweep]]\nkey = \"specimen.packing_seed\"\nvalues = [1, 2]\n"),
               Catch::Contains("specimen key cannot be swept"));
}

TEST_CASE("a cube too large for its balls and a runaway key are refused with short messages",
          "[study][errors]") {
    // 28,844 balls fill 0.66 of a 2 mm cube; of a 1e308 mm cube nothing.
    CHECK_THAT(error_of("[specimen]\nside_mm = 1e308\n"),
               Catch::Contains("specimen.side_mm") && Catch::Contains("would fill only"));
    CHECK_THAT(error_of("[specimen]\nside_mm = 3.0\n"), Catch::Contains("would fill only"));
    const std::string key(1 << 20, 'k');
    const std::string message = error_of("[field]\n" + key + " = 1\n");
    CHECK(message.size() < 300);
    CHECK_THAT(message, Catch::Contains("unknown key"));
}

namespace {
std::string error_of_set(const std::vector<std::string>& sets) {
    try {
        parse_study("", "s.toml", sets);
    } catch (const StudyError& e) {
        return e.what();
    }
    FAIL("expected a StudyError");
    return "";
}
}  // namespace

TEST_CASE("command-line overrides are applied to the file and validated exactly like it",
          "[study][set]") {
    auto with = [](const std::vector<std::string>& sets,
                   const std::string& text = "[field]\ncov = 0.3\n") {
        return parse_study(text, "s.toml", sets);
    };
    // A value in the file is replaced; a key the file lacks is added; a section too.
    CHECK(with({"field.cov=0.5"}).field.cov == 0.5);
    CHECK(with({"field.sof_m = 2e-3"}).field.sof_m[0] == 2e-3);
    CHECK(with({"monte_carlo.realizations=7"}).monte_carlo.realizations == 7);
    CHECK(with({"specimen.diameters_mm=[1.0, 1.5]"}).specimen.diameters_mm ==
          std::vector<double>{1.0, 1.5});
    // A bare word is a string, a quoted one too.
    CHECK(with({"field.kernel=exponential"}).field.kernel == "exponential");
    CHECK(with({"field.method=\"cholesky\""}).field.method == "cholesky");
    CHECK_THAT(error_of_set({"field.kernel=matern"}), Catch::Contains("--set field.kernel=matern"));
    // The later of two assignments wins, as a later line of a file would not (TOML refuses
    // a key twice), so that a script can append to a list of overrides.
    CHECK(with({"field.cov=0.5", "field.cov=0.7"}).field.cov == 0.7);

    auto error = [&](const std::vector<std::string>& sets) {
        try {
            with(sets);
        } catch (const StudyError& e) {
            return std::string(e.what());
        }
        FAIL("expected a StudyError");
        return std::string();
    };
    // Bad values are refused by the same checks as in the file, and the message names the
    // assignment instead of a line of the file.
    std::string msg = error({"field.cov=-1"});
    CHECK_THAT(msg, Catch::Contains("--set field.cov=-1"));
    CHECK_THAT(msg, Catch::Contains("field.cov"));
    CHECK_THAT(error({"field.covv=1"}), Catch::Contains("did you mean 'field.cov'"));
    CHECK_THAT(error({"field.cov=\"high\""}), Catch::Contains("expected a number"));
    CHECK_THAT(error({"monte_carlo.realizations=2.5"}), Catch::Contains("expected an integer"));
    // Malformed assignments.
    CHECK_THAT(error({"field.cov"}), Catch::Contains("expected section.key=value"));
    CHECK_THAT(error({"cov=0.3"}), Catch::Contains("expected section.key"));
    CHECK_THAT(error({"field.cov="}), Catch::Contains("no value"));
    CHECK_THAT(error({"field.cov=[1, "}), Catch::Contains("not a TOML value"));
    CHECK_THAT(error({"a b.c=1"}), Catch::Contains("expected section.key"));
    CHECK_THAT(error({"sweep.key=1"}), Catch::Contains("[[sweep]]"));
    // A cross-key check sees the override: radius_min above radius_max.
    CHECK_THAT(error({"specimen.radius_min_mm=0.05"}), Catch::Contains("radius"));
}

TEST_CASE("every bond law names real bond keys, and every bond key has a law that reads it",
          "[study][bond_law]") {
    const auto keys = rftdem::uq::schema_keys();
    std::set<std::string> read;
    for (const auto& law : rftdem::dem::bond_laws())
        for (const auto& p : law.parameters) {
            INFO(law.name << " reads bond." << p);
            CHECK(std::find(keys.begin(), keys.end(), "bond." + p) != keys.end());
            read.insert("bond." + p);
        }
    for (const auto& law : rftdem::dem::bond_laws())
        for (const auto& d : law.settings()) {  // the law's own settings, declared by the law
            INFO(law.name << " declares bond." << d.key);
            CHECK(std::find(keys.begin(), keys.end(), "bond." + d.key) != keys.end());
            read.insert("bond." + d.key);
        }
    for (const auto& k : keys)
        if (k.rfind("bond.", 0) == 0 && k != "bond.law") {
            INFO(k);
            CHECK(read.count(k) == 1);
        }
    // the schema table shows who reads what
    CHECK(rftdem::uq::schema_markdown().find("[parallel_bond]") !=
          std::string::npos);  // moment factor
}

TEST_CASE("a bond law's own settings are study keys, declared by the law", "[study][readings]") {
    // The parallel bond declares bond.shear_normal_stress and bond.stiffness_length
    // (dem/parallel_bond.cpp); the schema builds their keys, checks their values and writes
    // them out in full with the law's defaults (PFC's readings, docs/readings.md).
    const Study d = parse_study("", "d.toml");
    CHECK(d.bond.law_settings.empty());
    const std::string full = rftdem::uq::to_toml(d);
    CHECK_THAT(full, Catch::Contains("shear_normal_stress = \"average\"") &&
                         Catch::Contains("stiffness_length = \"radii_sum\""));
    const Study p = parse_study("[bond]\nshear_normal_stress = \"peak\"\n", "p.toml");
    CHECK(p.bond.law_settings.at("shear_normal_stress") == 1.0);
    CHECK_THAT(rftdem::uq::to_toml(p), Catch::Contains("shear_normal_stress = \"peak\""));
    // the full write-out parses back to the same study
    CHECK(rftdem::uq::to_toml(parse_study(rftdem::uq::to_toml(p), "p.toml")) ==
          rftdem::uq::to_toml(p));
    CHECK_THAT(error_of("[bond]\nshear_normal_stress = \"median\"\n"),
               Catch::Contains("bond.shear_normal_stress") && Catch::Contains("average, peak"));
    CHECK_THAT(error_of("[bond]\nstiffness_length = 1.0\n"),
               Catch::Contains("bond.stiffness_length"));
}

TEST_CASE("a bond key the chosen law does not read is refused, set or swept", "[study][errors]") {
    // The contact bond has no moments: beta_bar and the shear reading of the parallel bond
    // would change nothing, and a sweep over them would run identical cells.
    CHECK_THAT(
        error_of("[bond]\nlaw = \"contact_bond\"\nmoment_contribution = 0.5\n"),
        Catch::Contains("bond.moment_contribution") && Catch::Contains("does not read this key"));
    CHECK_THAT(error_of("[bond]\nlaw = \"contact_bond\"\nshear_normal_stress = \"peak\"\n"),
               Catch::Contains("bond.shear_normal_stress"));
    CHECK_THAT(
        error_of("[bond]\nlaw = \"contact_bond\"\n[[sweep]]\nkey = "
                 "\"bond.moment_contribution\"\nvalues = [0.5, 1.0]\n"),
        Catch::Contains("bond.moment_contribution") && Catch::Contains("does not read this key"));
    // at its default, or read by the law, a key is fine
    CHECK_NOTHROW(
        parse_study("[bond]\nlaw = \"contact_bond\"\nmoment_contribution = 1.0\n", "ok.toml"));
    CHECK_NOTHROW(
        parse_study("[bond]\nlaw = \"contact_bond\"\nradius_multiplier = 0.5\n", "ok.toml"));
}
