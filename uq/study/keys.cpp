// The schema's keys as the parser and the checks use them: lookup, "did you mean", values
// shown in messages, range and choice checks, numeric keys; and the public key functions of
// study.hpp that need no TOML.
#include "uq/study/keys.hpp"
#include "uq/stats/control_variate.hpp"

#include "dem/bond_law.hpp"
#include "field/kernel.hpp"
#include "field/sampler.hpp"
#include "uq/study/paths.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <functional>
#include <limits>
#include <map>
#include <set>

namespace rftdem::uq {
namespace schema_detail {

const Entry* find_entry(const std::string& key) {
    for (const auto& e : schema())
        if (e.key == key) return &e;
    return nullptr;
}

std::size_t edit_distance(const std::string& a, const std::string& b) {
    std::vector<std::size_t> prev(b.size() + 1), cur(b.size() + 1);
    for (std::size_t j = 0; j <= b.size(); ++j) prev[j] = j;
    for (std::size_t i = 1; i <= a.size(); ++i) {
        cur[0] = i;
        for (std::size_t j = 1; j <= b.size(); ++j) {
            std::size_t sub = prev[j - 1] + (a[i - 1] == b[j - 1] ? 0 : 1);
            cur[j] = std::min({prev[j] + 1, cur[j - 1] + 1, sub});
        }
        std::swap(prev, cur);
    }
    return prev[b.size()];
}

std::string did_you_mean(const std::string& wrong, const std::vector<std::string>& candidates) {
    if (wrong.size() > 100) return "";  // no key is that long; and the distance would cost seconds
    std::string best;
    std::size_t best_d = std::numeric_limits<std::size_t>::max();
    for (const auto& c : candidates) {
        std::size_t d = 2 * edit_distance(wrong, c);
        // a prefix ("field.sof" for "field.sof_m") is the likelier intent on a tie
        if (c.rfind(wrong, 0) == 0 || wrong.rfind(c, 0) == 0) d -= 1;
        if (d < best_d) best_d = d, best = c;
    }
    best_d = (best_d + 1) / 2;
    std::size_t limit = std::max<std::size_t>(2, wrong.size() / 3);
    if (best_d <= limit) return fmt::format(" (did you mean '{}'?)", best);
    return "";
}

std::vector<std::string> section_names() {
    std::vector<std::string> out;
    for (const auto& e : schema()) {
        std::string sec = e.key.substr(0, e.key.find('.'));
        if (std::find(out.begin(), out.end(), sec) == out.end()) out.push_back(sec);
    }
    out.push_back("sweep");
    return out;
}

// Shortest text that reads back as the same double, always a TOML float
// (exponent form for large and small magnitudes: 7e+08, 5e-05).
std::string format_real(double v) {
    const double mag = std::fabs(v);
    if (std::isfinite(v) && v != 0 && (mag >= 1e6 || mag < 1e-3)) {
        for (int digits = 0; digits <= 17; ++digits) {
            std::string s = fmt::format("{:.{}e}", v, digits);
            if (std::strtod(s.c_str(), nullptr) == v) return s;
        }
    }
    std::string s = fmt::format("{}", v);
    if (s.find_first_of(".eEn") == std::string::npos) s += ".0";
    return s;
}

std::string quote(const std::string& s) {
    std::string out = "\"";
    for (char c : s) {
        if (c == '"' || c == '\\') out += '\\';
        if (c == '\n') {
            out += "\\n";
            continue;
        }
        // TOML basic strings admit no control character but as an escape: written as is, the
        // stored study text would not parse back
        const auto u = static_cast<unsigned char>(c);
        if (u < 0x20 || u == 0x7f) {
            out += fmt::format("\\u{:04X}", u);
            continue;
        }
        out += c;
    }
    return out + "\"";
}

std::string format_value(const Value& v) {
    struct {
        std::string operator()(double d) const { return format_real(d); }
        std::string operator()(std::int64_t i) const { return fmt::format("{}", i); }
        std::string operator()(bool b) const { return b ? "true" : "false"; }
        std::string operator()(const std::string& s) const { return quote(s); }
        std::string operator()(const std::vector<double>& l) const {
            std::string out = "[";
            for (std::size_t i = 0; i < l.size(); ++i) out += (i ? ", " : "") + format_real(l[i]);
            return out + "]";
        }
        std::string operator()(const std::vector<std::string>& l) const {
            std::string out = "[";
            for (std::size_t i = 0; i < l.size(); ++i) out += (i ? ", " : "") + quote(l[i]);
            return out + "]";
        }
    } visitor;
    return std::visit(visitor, v);
}

// A key as shown in a message: a runaway key (a megabyte of letters) is cut like a value.
std::string shown_key(const std::string& key) {
    return key.size() > 60 ? key.substr(0, 57) + "..." : key;
}

[[noreturn]] void fail(const std::string& where, const std::string& key_in,
                       const std::string& value, const std::string& why) {
    const std::string key = shown_key(key_in);
    if (value.size() > 80) fail(where, key, value.substr(0, 77) + "...", why);
    if (value.empty()) throw StudyError(fmt::format("{}: key '{}': {}", where, key, why));
    throw StudyError(fmt::format("{}: key '{}' = {}: {}", where, key, value, why));
}

const char* kind_name(Kind k) {
    switch (k) {
        case Kind::real:
            return "a number";
        case Kind::integer:
            return "an integer";
        case Kind::boolean:
            return "true or false";
        case Kind::text:
            return "a string";
        case Kind::real_list:
            return "a list of numbers";
        case Kind::text_list:
            return "a list of strings";
        case Kind::real_or_triple:
            return "a number or a list of 3 numbers";
    }
    return "?";
}

void check_range(const Entry& e, double v, const std::string& where, const std::string& shown) {
    if (!e.range.contains(v))
        fail(where, e.key, shown,
             fmt::format("out of range: must be in {}{}", e.range.describe(),
                         e.unit != "-" ? " " + e.unit : ""));
}

void check_choice(const Entry& e, const std::string& s, const std::string& where) {
    if (e.choices.empty()) return;
    if (std::find(e.choices.begin(), e.choices.end(), s) != e.choices.end()) return;
    std::string list;
    for (const auto& c : e.choices) list += (list.empty() ? "" : ", ") + c;
    fail(where, e.key, quote(s),
         fmt::format("unknown value; one of: {}{}", list, did_you_mean(s, e.choices)));
}

bool is_numeric_scalar(const Entry& e) {
    return e.kind == Kind::real || e.kind == Kind::integer || e.kind == Kind::real_or_triple;
}

std::vector<std::string> numeric_keys() {
    std::vector<std::string> out;
    for (const auto& e : schema())
        if (is_numeric_scalar(e)) out.push_back(e.key);
    return out;
}

// Applies one numeric value to a key with the schema's checks; `where` locates errors.
void set_numeric_at(Study& study, const std::string& key, double value, const std::string& where) {
    const Entry* e = find_entry(key);
    if (!e || !is_numeric_scalar(*e))
        fail(where, key, format_real(value),
             "not a numeric study key" + did_you_mean(key, numeric_keys()));
    const std::string shown = format_real(value);
    check_range(*e, value, where, shown);
    if (e->kind == Kind::integer) {
        if (value != std::floor(value)) fail(where, key, shown, "must be an integer");
        e->set(study, static_cast<std::int64_t>(value));
    } else {
        e->set(study, value);
    }
}

}  // namespace schema_detail

using namespace schema_detail;

void set_numeric(Study& study, const std::string& key, double value) {
    set_numeric_at(study, key, value, study.source.empty() ? "study" : study.source.string());
}

double get_numeric(const Study& study, const std::string& key) {
    const Entry* e = find_entry(key);
    if (!e || !is_numeric_scalar(*e))
        throw StudyError(fmt::format("'{}' is not a numeric study key", key));
    Value v = e->get(study);
    if (auto d = std::get_if<double>(&v)) return *d;
    if (auto i = std::get_if<std::int64_t>(&v)) return static_cast<double>(*i);
    return std::get<std::vector<double>>(v).at(0);
}

bool is_real_key(const std::string& key) {
    const Entry* e = find_entry(key);
    return e && (e->kind == Kind::real || e->kind == Kind::real_or_triple);
}

std::vector<std::string> split_tied_keys(const std::string& variable) {
    std::vector<std::string> out;
    std::size_t start = 0;
    while (true) {
        const std::size_t plus = variable.find('+', start);
        std::string key =
            variable.substr(start, plus == std::string::npos ? std::string::npos : plus - start);
        const auto first = key.find_first_not_of(' ');
        const auto end = key.find_last_not_of(' ');
        out.push_back(first == std::string::npos ? std::string()
                                                 : key.substr(first, end - first + 1));
        if (plus == std::string::npos) return out;
        start = plus + 1;
    }
}

double lsq_modulus_half_width(double n) {
    // 1.96 standard deviations; sd * sqrt(n) measured 0.91 (n = 10) to 1.0 (n = 120) on
    // samples of a Weibull law, 0.98 at n = 60.
    return 1.96 * 0.98 / std::sqrt(std::max(n, 1.0));
}

std::vector<std::string> schema_keys() {
    std::vector<std::string> out;
    for (const auto& e : schema()) out.push_back(e.key);
    return out;
}

std::string schema_markdown() {
    Study defaults;
    defaults.study.name = "<stem>";
    defaults.study.output = "<stem>.h5";
    std::string out =
        "| key | type | unit | default | range | meaning |\n|---|---|---|---|---|---|\n";
    for (const auto& e : schema()) {
        std::string type;
        switch (e.kind) {
            case Kind::real:
                type = "float";
                break;
            case Kind::integer:
                type = "integer";
                break;
            case Kind::boolean:
                type = "bool";
                break;
            case Kind::text:
                type = "string";
                break;
            case Kind::real_list:
                type = "float list";
                break;
            case Kind::text_list:
                type = "string list";
                break;
            case Kind::real_or_triple:
                type = "float or [x,y,z]";
                break;
        }
        std::string range;
        if (!e.choices.empty()) {
            for (const auto& c : e.choices) range += (range.empty() ? "" : ", ") + c;
        } else if (e.kind != Kind::boolean && e.kind != Kind::text && e.kind != Kind::text_list &&
                   (std::isfinite(e.range.min) || std::isfinite(e.range.max))) {
            range = e.range.describe();
        }
        Value v = e.get(defaults);
        if (e.kind == Kind::real_or_triple) {
            const double first = std::get<std::vector<double>>(v)[0];  // copy before reassigning v
            v = first;
        }
        std::string dflt = format_value(v);
        if (auto s = std::get_if<std::string>(&v); s && s->empty()) dflt = "(see meaning)";
        out += fmt::format("| `{}` | {} | {} | `{}` | {} | {} |\n", e.key, type, e.unit, dflt,
                           range.empty() ? "-" : range, e.meaning);
    }
    out +=
        "| `[[sweep]] key` | string | - | - | a numeric key above | one axis of the sweep grid |\n";
    out += "| `[[sweep]] values` | float list | as key | - | the key's range | its values |\n";
    return out;
}

RandomProperties random_properties(const Study& s) {
    RandomProperties r;
    for (const auto& name : s.field.properties) {
        if (name == "modulus")
            r.modulus = true;
        else if (name == "tensile_strength")
            r.tensile_strength = true;
        else if (name == "cohesion")
            r.cohesion = true;
        else if (name == "friction_angle")
            r.friction_angle = true;
        else
            throw std::invalid_argument("unknown random property '" + name + "'");
    }
    return r;
}

}  // namespace rftdem::uq
