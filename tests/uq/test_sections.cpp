// A section declared by a part above uq/ (as calibration/ declares [calibration]): its keys
// join the schema, its values live in the study, its checks run after uq's, and a program that
// does not declare it refuses the table. Its own executable, since a declaration is for the
// whole process.
#include <catch2/catch.hpp>

#include <string>

#include "uq/study/keys.hpp"
#include "uq/study/schema.hpp"
#include "uq/study/study.hpp"

using namespace rftdem::uq;
using namespace rftdem::uq::schema_detail;

namespace {

struct ProbeSection {
    double level = 2.5;
    std::string mode = "a";
};

ProbeSection& probe(Study& s) { return section_slot<ProbeSection>(s, "probe"); }

std::vector<Entry> probe_entries() {
    return {real("probe.level", [](Study& x) -> double& { return probe(x).level; }, "-",
                 "a level in (0, 10]", {0, 10, true, false}),
            text("probe.mode", [](Study& x) -> std::string& { return probe(x).mode; }, "a choice",
                 {"a", "b"})};
}

void probe_check(const Study& s, const std::function<std::string(const std::string&)>& where) {
    const auto& p = section_slot<ProbeSection>(s, "probe");
    if (p.mode == "b" && p.level > 5)
        fail(where("probe.level"), "probe.level", format_real(p.level), "above 5 in mode b");
}

std::string error_of(const std::string& text) {
    try {
        (void)parse_study(text, "probe.toml");
    } catch (const StudyError& e) {
        return e.what();
    }
    return "";
}

}  // namespace

TEST_CASE("a declared section: refused before, parsed, checked and written back after") {
    // Before the declaration the table is no section of the schema, like [calibration] in a
    // program that links uq/ alone.
    CHECK_THAT(error_of("[probe]\nlevel = 3.0\n"), Catch::Contains("probe"));
    CHECK_FALSE(error_of("[probe]\nlevel = 3.0\n").empty());
    const std::size_t before = schema().size();

    declare_section({"probe", &probe_entries, &probe_check});
    declare_section({"probe", &probe_entries, &probe_check});  // a second time: no change
    CHECK(schema().size() == before + 2);
    CHECK(schema().back().key == "probe.mode");  // after uq's own keys

    // Absent: the defaults, read and written; a study without the table reads them too.
    const Study bare = parse_study("", "probe.toml");
    CHECK(section_slot<ProbeSection>(bare, "probe").level == 2.5);
    CHECK(to_toml(bare).find("[probe]\nlevel = 2.5\nmode = \"a\"\n") != std::string::npos);

    // Present: parsed into the study, written back, parsed again to the same study.
    const Study set = parse_study("[probe]\nlevel = 4.0\nmode = \"b\"\n", "probe.toml");
    CHECK(section_slot<ProbeSection>(set, "probe").level == 4.0);
    CHECK(section_slot<ProbeSection>(set, "probe").mode == "b");
    CHECK(to_toml(parse_study(to_toml(set), "again.toml")) == to_toml(set));

    // The key's own range, its choices and the section's check between keys, each naming the
    // file and the key.
    CHECK_THAT(error_of("[probe]\nlevel = 11.0\n"), Catch::Contains("probe.toml") &&
                                                        Catch::Contains("probe.level") &&
                                                        Catch::Contains("out of range"));
    CHECK_THAT(error_of("[probe]\nmode = \"c\"\n"), Catch::Contains("probe.mode"));
    CHECK_THAT(error_of("[probe]\nlevel = 6.0\nmode = \"b\"\n"),
               Catch::Contains("probe.level") && Catch::Contains("above 5 in mode b"));
    CHECK(error_of("[probe]\nlevel = 6.0\nmode = \"a\"\n").empty());
}
