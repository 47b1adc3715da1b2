#pragma once
// The study file's schema, inside uq/study/: one Entry per key (type, unit, meaning, range,
// choices, and how to read and set it in a Study), the builders a section's keys are declared
// with, and the table itself (schema.cpp). study.cpp parses, checks and writes studies through
// it; `rftdem schema` and docs/schema.md print it.
#include <algorithm>
#include <any>
#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <memory>
#include <string>
#include <variant>
#include <vector>

#include <fmt/format.h>

#include "dem/bond_law.hpp"
#include "uq/study/study.hpp"

namespace rftdem::uq::schema_detail {

using Value = std::variant<double, std::int64_t, bool, std::string, std::vector<double>,
                           std::vector<std::string>>;

enum class Kind { real, integer, boolean, text, real_list, text_list, real_or_triple };

constexpr double inf = std::numeric_limits<double>::infinity();

struct Range {
    double min = -inf, max = inf;
    bool min_open = false, max_open = false;
    bool contains(double v) const {
        if (!std::isfinite(v)) return false;
        if (min_open ? !(v > min) : !(v >= min)) return false;
        if (max_open ? !(v < max) : !(v <= max)) return false;
        return true;
    }
    std::string describe() const {
        std::string lo =
            std::isfinite(min) ? fmt::format("{}{}", min_open ? "(" : "[", min) : "(-inf";
        std::string hi =
            std::isfinite(max) ? fmt::format("{}{}", max, max_open ? ")" : "]") : "inf)";
        return lo + ", " + hi;
    }
};

struct Entry {
    std::string key;  // section.name
    Kind kind;
    std::string unit;
    std::string meaning;
    Range range;
    std::vector<std::string> choices;  // allowed strings (empty: any)
    std::function<Value(const Study&)> get;
    std::function<void(Study&, const Value&)> set;
    std::size_t min_items = 0;  // lists
};

// Field accessors for the schema table.
template <class T>
using Member = std::function<T&(Study&)>;

inline Entry real(std::string key, std::function<double&(Study&)> ref, std::string unit,
                  std::string meaning, Range range) {
    Entry e{std::move(key), Kind::real, std::move(unit), std::move(meaning), range, {}, {}, {}};
    e.get = [ref](const Study& s) { return Value{ref(const_cast<Study&>(s))}; };
    e.set = [ref](Study& s, const Value& v) { ref(s) = std::get<double>(v); };
    return e;
}
template <class Int>
Entry integer(std::string key, std::function<Int&(Study&)> ref, std::string unit,
              std::string meaning, Range range) {
    Entry e{std::move(key), Kind::integer, std::move(unit), std::move(meaning), range, {}, {}, {}};
    e.get = [ref](const Study& s) {
        return Value{static_cast<std::int64_t>(ref(const_cast<Study&>(s)))};
    };
    e.set = [ref](Study& s, const Value& v) {
        ref(s) = static_cast<Int>(std::get<std::int64_t>(v));
    };
    return e;
}
inline Entry boolean(std::string key, std::function<bool&(Study&)> ref, std::string meaning) {
    Entry e{std::move(key), Kind::boolean, "-", std::move(meaning), {}, {}, {}, {}};
    e.get = [ref](const Study& s) { return Value{ref(const_cast<Study&>(s))}; };
    e.set = [ref](Study& s, const Value& v) { ref(s) = std::get<bool>(v); };
    return e;
}
inline Entry text(std::string key, std::function<std::string&(Study&)> ref, std::string meaning,
                  std::vector<std::string> choices = {}) {
    Entry e{std::move(key), Kind::text, "-", std::move(meaning), {}, std::move(choices), {}, {}};
    e.get = [ref](const Study& s) { return Value{ref(const_cast<Study&>(s))}; };
    e.set = [ref](Study& s, const Value& v) { ref(s) = std::get<std::string>(v); };
    return e;
}
inline Entry real_list(std::string key, std::function<std::vector<double>&(Study&)> ref,
                       std::string unit, std::string meaning, Range range, std::size_t min_items) {
    Entry e{
        std::move(key), Kind::real_list, std::move(unit), std::move(meaning), range, {}, {}, {}};
    e.min_items = min_items;
    e.get = [ref](const Study& s) { return Value{ref(const_cast<Study&>(s))}; };
    e.set = [ref](Study& s, const Value& v) { ref(s) = std::get<std::vector<double>>(v); };
    return e;
}
inline Entry text_list(std::string key, std::function<std::vector<std::string>&(Study&)> ref,
                       std::string meaning, std::vector<std::string> choices,
                       std::size_t min_items) {
    Entry e{
        std::move(key), Kind::text_list, "-", std::move(meaning), {}, std::move(choices), {}, {}};
    e.min_items = min_items;
    e.get = [ref](const Study& s) { return Value{ref(const_cast<Study&>(s))}; };
    e.set = [ref](Study& s, const Value& v) { ref(s) = std::get<std::vector<std::string>>(v); };
    return e;
}

constexpr Range positive{0, inf, true, false};
constexpr Range non_negative{0, inf, false, false};
constexpr Range fraction_open{0, 1, true, true};
constexpr Range unit_interval{0, 1, false, false};

inline const std::vector<std::string> kPropertyNames{"modulus", "tensile_strength", "cohesion",
                                                     "friction_angle"};

// True if the bond law `law` reads the bond key `key` ("bond.<name>").
inline bool law_reads(const dem::BondLawEntry& law, const std::string& key) {
    const std::string name = key.substr(5);
    const auto& own = law.settings();
    return std::find(law.parameters.begin(), law.parameters.end(), name) != law.parameters.end() ||
           std::any_of(own.begin(), own.end(),
                       [&](const dem::LawSetting& d) { return d.key == name; });
}

// The table: every key of a study file, in the order `rftdem schema` prints them (the declared
// sections' keys last).
const std::vector<Entry>& schema();

// A section declared by a part above uq/ (calibration/ declares [calibration], as a LAMMPS
// style reads its own coefficients): its keys, appended to the schema after uq's own, and its
// checks between keys, run after uq's. Its values live in the Study's `sections` under its
// name; section_slot() reads and writes them.
struct SectionOwner {
    std::string name;
    std::vector<Entry> (*entries)();
    void (*check)(const Study&, const std::function<std::string(const std::string&)>& where);
};
// Declares a section once (a second declaration of the same name changes nothing). Call it
// before the first study is parsed, from one thread.
void declare_section(const SectionOwner& owner);
const std::vector<SectionOwner>& section_owners();

// The values of section `name` in a study, created with their defaults on first write; a study
// without them reads the defaults.
template <class T>
T& section_slot(Study& s, const std::string& name) {
    std::any& slot = s.sections[name];
    if (!slot.has_value()) slot = T{};
    return std::any_cast<T&>(slot);
}
template <class T>
const T& section_slot(const Study& s, const std::string& name) {
    static const T defaults{};
    const auto it = s.sections.find(name);
    return it == s.sections.end() || !it->second.has_value() ? defaults
                                                             : std::any_cast<const T&>(it->second);
}

}  // namespace rftdem::uq::schema_detail
