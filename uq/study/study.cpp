// Study-file parsing: the TOML text, inheritance, overrides, writing a study back out.
// toml++ is confined to this translation unit; the key helpers are in keys.cpp and the checks
// between keys in checks.cpp.
#include "uq/study/study.hpp"
#include "uq/study/keys.hpp"
#include "uq/stats/control_variate.hpp"

#include "dem/bond_law.hpp"
#include "field/kernel.hpp"
#include "field/sampler.hpp"
#include "uq/study/paths.hpp"
#include "uq/study/schema.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <fstream>
#include <functional>
#include <limits>
#include <map>
#include <set>
#include <sstream>

#define TOML_EXCEPTIONS 1
#include <toml++/toml.h>

namespace rftdem::uq {
using namespace schema_detail;
namespace {

// Error context: the file name and the line of a node, if known.
struct Context {
    std::string file;
    std::string where(const toml::source_region& src) const {
        if (src.begin.line > 0) return fmt::format("{}:{}", file, src.begin.line);
        return file;
    }
};

std::string node_text(const toml::node& n) {
    std::ostringstream os;
    if (auto s = n.as_string()) return quote(s->get());
    if (auto f = n.as_floating_point()) return format_real(f->get());
    if (auto a = n.as_array()) {
        std::string out = "[";
        for (std::size_t i = 0; i < a->size(); ++i) out += (i ? ", " : "") + node_text(*a->get(i));
        out += "]";
        return out.size() > 60 ? out.substr(0, 57) + "..." : out;
    }
    n.visit([&](auto&& v) { os << v; });
    std::string out = os.str();
    if (out.size() > 60) out = out.substr(0, 57) + "...";
    return out;
}

std::optional<double> as_number(const toml::node& n) {
    if (auto f = n.as_floating_point()) return f->get();
    if (auto i = n.as_integer()) return static_cast<double>(i->get());
    return std::nullopt;
}

Value convert(const Entry& e, const toml::node& n, const std::string& where) {
    const std::string shown = node_text(n);
    auto wrong_type = [&]() -> Value {
        fail(where, e.key, shown, fmt::format("wrong type: expected {}", kind_name(e.kind)));
    };
    switch (e.kind) {
        case Kind::real: {
            auto v = as_number(n);
            if (!v) return wrong_type();
            check_range(e, *v, where, shown);
            return *v;
        }
        case Kind::integer: {
            auto i = n.as_integer();
            if (!i) return wrong_type();
            check_range(e, static_cast<double>(i->get()), where, shown);
            return i->get();
        }
        case Kind::boolean: {
            auto b = n.as_boolean();
            if (!b) return wrong_type();
            return b->get();
        }
        case Kind::text: {
            auto s = n.as_string();
            if (!s) return wrong_type();
            check_choice(e, s->get(), where);
            return s->get();
        }
        case Kind::real_list:
        case Kind::real_or_triple: {
            if (e.kind == Kind::real_or_triple) {
                if (auto v = as_number(n)) {
                    check_range(e, *v, where, shown);
                    return *v;
                }
            }
            auto a = n.as_array();
            if (!a) return wrong_type();
            std::vector<double> out;
            for (const auto& item : *a) {
                auto v = as_number(item);
                if (!v) return wrong_type();
                check_range(e, *v, where, shown);
                out.push_back(*v);
            }
            if (e.kind == Kind::real_or_triple && out.size() != 3)
                fail(where, e.key, shown, "expected one number or a list of exactly 3 ([x, y, z])");
            if (out.size() < e.min_items)
                fail(where, e.key, shown, fmt::format("needs at least {} value(s)", e.min_items));
            return out;
        }
        case Kind::text_list: {
            auto a = n.as_array();
            if (!a) return wrong_type();
            std::vector<std::string> out;
            for (const auto& item : *a) {
                auto s = item.as_string();
                if (!s) return wrong_type();
                check_choice(e, s->get(), where);
                if (std::find(out.begin(), out.end(), s->get()) != out.end())
                    fail(where, e.key, shown, fmt::format("'{}' is listed twice", s->get()));
                out.push_back(s->get());
            }
            if (out.size() < e.min_items)
                fail(where, e.key, shown, fmt::format("needs at least {} value(s)", e.min_items));
            return out;
        }
    }
    return wrong_type();
}

}  // namespace

std::filesystem::path Study::output_path() const {
    std::filesystem::path out = study.output;
    if (out.is_relative()) out = source.parent_path() / out;
    return out;
}

std::vector<std::filesystem::path> Study::reuse_paths() const {
    std::vector<std::filesystem::path> out;
    for (const auto& r : study.reuse) {
        std::filesystem::path p = r;
        out.push_back(p.is_relative() ? source.parent_path() / p : p);
    }
    return out;
}

std::string SweepPoint::label() const {
    if (assignments.empty()) return "base";
    std::string out;
    for (const auto& [k, v] : assignments)
        out += (out.empty() ? "" : ", ") + k + "=" + format_real(v);
    return out;
}

namespace {
Study load_study_chain(const std::filesystem::path& path,
                       std::vector<std::filesystem::path>& chain);

// A study file's text: a regular file of at most kMaxStudyFileBytes (a FIFO or /dev/zero
// would block or never end).
std::string read_study_text(const std::filesystem::path& path) {
    try {
        return read_text_file(path, kMaxStudyFileBytes, "study file");
    } catch (const StudyError&) {
        throw;
    } catch (const InputError& e) {
        throw StudyError(e.what());
    }
}

// Deepest study.base chain: a study inherits a calibrated set, which may inherit another; a
// chain longer than this is a mistake (and would exhaust the stack).
constexpr std::size_t kMaxBaseDepth = 32;

// Most cells (sweep points x sizes) a study may have: a campaign has about a hundred.
constexpr double kMaxCells = 1e5;

// Reads study.base, if any, and loads that study (recursively) as the starting point.
std::optional<Study> load_base(const toml::table& root, const std::filesystem::path& path,
                               const Context& ctx, std::vector<std::filesystem::path>& chain) {
    const toml::node* node = root.at_path("study.base").node();
    if (!node) return std::nullopt;
    const std::string here = ctx.where(node->source());
    auto text = node->as_string();
    if (!text) fail(here, "study.base", node_text(*node), "wrong type: expected a string");
    if (text->get().empty()) return std::nullopt;
    std::filesystem::path base = text->get();
    if (base.is_relative()) base = path.parent_path() / base;
    std::error_code ec;
    if (!std::filesystem::is_regular_file(base, ec))
        fail(here, "study.base", quote(text->get()),
             fmt::format("base study not found (looked for {})", base.string()));
    const auto canonical = std::filesystem::weakly_canonical(base, ec);
    if (chain.size() >= kMaxBaseDepth)
        fail(here, "study.base", quote(text->get()),
             fmt::format("more than {} study files deep (a study inherits at most {} bases)",
                         kMaxBaseDepth, kMaxBaseDepth - 1));
    for (const auto& seen : chain)
        if (seen == canonical) {
            std::string cycle;
            for (const auto& c : chain) cycle += c.filename().string() + " -> ";
            fail(here, "study.base", quote(text->get()),
                 fmt::format("inheritance cycle: {}{}", cycle, canonical.filename().string()));
        }
    return load_study_chain(base, chain);
}
}  // namespace

Study parse_study_in_chain(const std::string& text_in, const std::filesystem::path& path,
                           std::vector<std::filesystem::path>& chain,
                           const std::vector<std::string>& overrides = {});

Study parse_study(const std::string& text_in, const std::filesystem::path& path,
                  const std::vector<std::string>& overrides) {
    std::vector<std::filesystem::path> chain;
    std::error_code ec;
    if (!path.empty()) chain.push_back(std::filesystem::weakly_canonical(path, ec));
    return parse_study_in_chain(text_in, path, chain, overrides);
}

namespace {
bool is_bare_key(const std::string& k) {
    return !k.empty() && k.size() <= 64 && std::all_of(k.begin(), k.end(), [](unsigned char c) {
        return std::isalnum(c) || c == '_';
    });
}

// Applies "section.key=value" assignments to the parsed file. Each is parsed as a one-key
// TOML document whose source is the assignment itself, so that every later message about the
// key names it.
// Returns, for each key set (and each section created), the assignment that set it: toml++
// does not carry a source region through a moved value, so messages find it here.
std::map<std::string, std::string> apply_overrides(toml::table& root,
                                                   const std::vector<std::string>& overrides) {
    std::map<std::string, std::string> where;
    for (const auto& o : overrides) {
        const std::string label = "--set " + (o.size() > 80 ? o.substr(0, 77) + "..." : o);
        const auto eq = o.find('=');
        auto trim = [](std::string t) {
            const auto a = t.find_first_not_of(" \t"), b = t.find_last_not_of(" \t");
            return a == std::string::npos ? std::string() : t.substr(a, b - a + 1);
        };
        const std::string key = eq == std::string::npos ? trim(o) : trim(o.substr(0, eq));
        if (eq == std::string::npos || key.empty())
            throw StudyError(label + ": expected section.key=value, e.g. --set field.cov=0.5");
        const std::string value = trim(o.substr(eq + 1));
        // one assignment is one line: a line break would start another key, silently
        if (o.find_first_of("\n\r") != std::string::npos)
            throw StudyError(
                fmt::format("{}: key '{}': the value holds a line break; give one --set per key",
                            label, shown_key(key)));
        const auto dot = key.find('.');
        const std::string section = dot == std::string::npos ? std::string() : key.substr(0, dot);
        const std::string name = dot == std::string::npos ? std::string() : key.substr(dot + 1);
        if (!is_bare_key(section) || !is_bare_key(name))
            throw StudyError(fmt::format(
                "{}: key '{}': expected section.key (letters, digits, '_'), e.g. field.cov", label,
                shown_key(key)));
        if (section == "sweep")
            throw StudyError(label +
                             ": sweeps are written in the study file ([[sweep]]), not set from the "
                             "command line");
        if (value.empty())
            throw StudyError(fmt::format("{}: key '{}': no value after '='", label, key));
        toml::table parsed;
        try {
            parsed = toml::parse("[" + section + "]\n" + name + " = " + value + "\n", label);
        } catch (const toml::parse_error&) {
            // A bare word is a string (--set field.kernel=kl); anything else must be TOML.
            if (value.find_first_of("\"'[]{}=#\\\n") != std::string::npos)
                throw StudyError(fmt::format(
                    "{}: key '{}' = {}: not a TOML value (strings in quotes, lists in [ ])", label,
                    key, value.size() > 80 ? value.substr(0, 77) + "..." : value));
            parsed = toml::parse("[" + section + "]\n" + name + " = \"" + value + "\"\n", label);
        }
        toml::node* existing = root.get(section);
        if (existing && !existing->is_table())
            throw StudyError(
                fmt::format("{}: '{}' is not a section in the study file", label, section));
        where[key] = label;
        toml::table& section_table = *parsed.get(section)->as_table();
        if (!existing) {
            where[section] = label;
            root.insert_or_assign(section, std::move(section_table));
            continue;
        }
        toml::table& dest = *existing->as_table();
        section_table.get(name)->visit(
            [&](auto&& node) { dest.insert_or_assign(name, std::move(node)); });
    }
    return where;
}
}  // namespace

Study parse_study_in_chain(const std::string& text_in, const std::filesystem::path& path,
                           std::vector<std::filesystem::path>& chain,
                           const std::vector<std::string>& overrides) {
    Context ctx{path.string()};
    toml::table root;
    try {
        root = toml::parse(text_in, path.string());
    } catch (const toml::parse_error& err) {
        throw StudyError(fmt::format("{}:{}: TOML syntax error: {}", path.string(),
                                     err.source().begin.line, err.description()));
    }
    const auto overridden = apply_overrides(root, overrides);
    auto override_or = [&](const std::string& key, const std::string& fallback) {
        const auto it = overridden.find(key);
        return it == overridden.end() ? fallback : it->second;
    };

    Study study;
    if (auto base = load_base(root, path, ctx, chain)) {
        study = std::move(*base);
        // A base's identity is its own: the name and the results file come from this file.
        study.study.name.clear();
        study.study.output.clear();
        study.study.reuse.clear();
        std::error_code ec;
        study.bases.insert(study.bases.begin(),
                           std::filesystem::weakly_canonical(study.source, ec));
        if (root.get("sweep")) study.sweeps.clear();
    }
    study.source = path;
    std::map<std::string, std::string> located;  // key -> "file:line"
    auto where = [&](const std::string& key) {
        auto it = located.find(key);
        if (it != located.end()) return it->second;
        if (!study.bases.empty())
            return ctx.file + " (value from base " + study.bases.front().string() + ")";
        return ctx.file + " (default value)";
    };

    const auto sections = section_names();
    for (const auto& [sec_key, sec_node] : root) {
        const std::string sec{sec_key.str()};
        const std::string at = override_or(sec, ctx.where(sec_node.source()));
        if (sec == "sweep") continue;
        auto table = sec_node.as_table();
        if (!table) {
            if (std::find(sections.begin(), sections.end(), sec) == sections.end()) {
                // maybe a key written without its section, e.g. cov = 0.3
                std::vector<std::string> bare;
                for (const auto& e : schema()) bare.push_back(e.key.substr(e.key.find('.') + 1));
                std::string hint;
                for (const auto& e : schema())
                    if (e.key.substr(e.key.find('.') + 1) == sec) {
                        hint = fmt::format(" (did you mean '{}' under [{}]?)", sec,
                                           e.key.substr(0, e.key.find('.')));
                        break;
                    }
                fail(at, sec, node_text(sec_node),
                     "unknown top-level key" + (hint.empty() ? did_you_mean(sec, sections) : hint));
            }
            fail(at, sec, node_text(sec_node), fmt::format("expected a table [{}]", sec));
        }
        if (std::find(sections.begin(), sections.end(), sec) == sections.end())
            fail(at, sec, "", "unknown section" + did_you_mean(sec, sections));
        for (const auto& [key_name, node] : *table) {
            const std::string key = sec + "." + std::string(key_name.str());
            const std::string here = override_or(key, ctx.where(node.source()));
            const Entry* e = find_entry(key);
            if (!e) {
                std::vector<std::string> in_section;
                for (const auto& en : schema())
                    if (en.key.rfind(sec + ".", 0) == 0) in_section.push_back(en.key);
                std::string hint = did_you_mean(key, in_section);
                if (hint.empty()) hint = did_you_mean(key, schema_keys());
                fail(here, key, node_text(node), "unknown key" + hint);
            }
            e->set(study, convert(*e, node, here));
            located[key] = here;
        }
    }

    // [[sweep]]: each an axis of the grid.
    if (auto sweep_node = root.get("sweep")) {
        auto arr = sweep_node->as_array();
        if (!arr || !arr->is_array_of_tables())
            fail(ctx.where(sweep_node->source()), "sweep", "",
                 "expected [[sweep]] tables, each with key = \"section.name\" and values = [...]");
        std::set<std::string> seen;
        for (const auto& item : *arr) {
            const auto& t = *item.as_table();
            const std::string here = ctx.where(t.source());
            Sweep sweep;
            for (const auto& [k, n] : t) {
                const std::string name{k.str()};
                const std::string at = ctx.where(n.source());
                if (name == "key") {
                    auto s = n.as_string();
                    if (!s) fail(at, "sweep.key", node_text(n), "wrong type: expected a string");
                    sweep.key = s->get();
                } else if (name == "values") {
                    auto a = n.as_array();
                    if (!a)
                        fail(at, "sweep.values", node_text(n),
                             "wrong type: expected a list of numbers");
                    for (const auto& v : *a) {
                        auto d = as_number(v);
                        if (!d)
                            fail(at, "sweep.values", node_text(n),
                                 "wrong type: expected a list of numbers");
                        sweep.values.push_back(*d);
                    }
                } else {
                    fail(at, "sweep." + name, node_text(n),
                         "unknown key" + did_you_mean(name, {"key", "values"}));
                }
            }
            if (sweep.key.empty())
                fail(here, "sweep.key", "", "missing: which key does this sweep vary?");
            if (sweep.values.empty())
                fail(here, "sweep.values", "", "missing or empty list of values");
            if (sweep.key == "specimen.diameters_mm")
                fail(here, "sweep.key", quote(sweep.key),
                     "particle sizes are already an axis: list them in specimen.diameters_mm");
            if (sweep.key.rfind("specimen.", 0) == 0)
                fail(here, "sweep.key", quote(sweep.key),
                     "the mother cube and the carving are built once per study; a specimen key "
                     "cannot "
                     "be swept (run one study per value, or inherit a base study and override it)");
            if (!seen.insert(sweep.key).second)
                fail(here, "sweep.key", quote(sweep.key), "swept twice");
            for (double v : sweep.values) {
                Study probe = study;
                set_numeric_at(probe, sweep.key, v, here);
                located.try_emplace(sweep.key, here);
                validate_cross(probe, where);
            }
            study.sweeps.push_back(std::move(sweep));
        }
    }

    // The grid is bounded before it is built: a few lines of [[sweep]] can describe more cells
    // than any machine runs (each a Monte Carlo), or than memory holds.
    {
        double cells =
            static_cast<double>(std::max<std::size_t>(1, study.specimen.diameters_mm.size()));
        for (const auto& sw : study.sweeps) cells *= static_cast<double>(sw.values.size());
        if (cells > kMaxCells)
            fail(ctx.file, "sweep", fmt::format("{:.0f} cells", cells),
                 fmt::format("the sweep grid times the sizes has more than the {:.0f} cells a "
                             "study may have; split it into several studies",
                             kMaxCells));
    }
    // Every combination of the grid, not only each axis against the other keys: two axes
    // can together break a rule that each passes alone.
    for (const auto& point :
         study.sweeps.empty() ? std::vector<SweepPoint>{} : sweep_points(study)) {
        auto at = [&](const std::string& key) {
            for (const auto& [k, v] : point.assignments)
                if (k == key) return where(k) + " (sweep point " + point.label() + ")";
            return where(key) + " (sweep point " + point.label() + ")";
        };
        validate_cross(point.study, at);
    }
    const std::string stem = path.stem().string().empty() ? "study" : path.stem().string();
    if (study.study.name.empty()) study.study.name = stem;
    if (study.study.output.empty()) study.study.output = stem + ".h5";
    study.study.base.clear();  // merged: the study is complete without its base
    validate_cross(study, where);
    return study;
}

namespace {
Study load_study_chain(const std::filesystem::path& path,
                       std::vector<std::filesystem::path>& chain) {
    std::error_code ec;
    chain.push_back(std::filesystem::weakly_canonical(path, ec));
    Study s = parse_study_in_chain(read_study_text(path), path, chain);
    chain.pop_back();
    return s;
}
}  // namespace

Study load_study(const std::filesystem::path& path, const std::vector<std::string>& overrides) {
    return parse_study(read_study_text(path), path, overrides);
}

std::string to_toml(const Study& s) {
    std::string out = "# rftdem study, every key written out (defaults filled in)\n";
    std::string section;
    for (const auto& e : schema()) {
        std::string sec = e.key.substr(0, e.key.find('.'));
        if (sec != section) {
            out += fmt::format("\n[{}]\n", sec);
            section = sec;
        }
        Value v = e.get(s);
        if (e.kind == Kind::real_or_triple) {
            const std::vector<double> l =
                std::get<std::vector<double>>(v);  // copy: v is reassigned
            if (l[0] == l[1] && l[1] == l[2]) v = l[0];
        }
        out += fmt::format("{} = {}\n", e.key.substr(e.key.find('.') + 1), format_value(v));
    }
    for (const auto& sw : s.sweeps)
        out += fmt::format("\n[[sweep]]\nkey = {}\nvalues = {}\n", quote(sw.key),
                           format_value(sw.values));
    return out;
}

std::string changed_keys_toml(const Study& s) {
    static const Study defaults{};
    std::string out;
    for (const auto& e : schema()) {
        const std::string value = format_value(e.get(s));
        if (value != format_value(e.get(defaults))) out += fmt::format("{} = {}\n", e.key, value);
    }
    for (const auto& sw : s.sweeps)
        out += fmt::format("[[sweep]]\nkey = {}\nvalues = {}\n", quote(sw.key),
                           format_value(sw.values));
    return out;
}

std::vector<SweepPoint> sweep_points(const Study& study) {
    std::vector<SweepPoint> points;
    std::vector<std::size_t> index(study.sweeps.size(), 0);
    while (true) {
        SweepPoint p;
        p.index = static_cast<int>(points.size());
        p.study = study;
        for (std::size_t a = 0; a < study.sweeps.size(); ++a) {
            const auto& sw = study.sweeps[a];
            p.assignments.emplace_back(sw.key, sw.values[index[a]]);
            set_numeric(p.study, sw.key, sw.values[index[a]]);
        }
        points.push_back(std::move(p));
        // odometer over the axes, last axis fastest
        std::size_t a = study.sweeps.size();
        while (a > 0) {
            --a;
            if (++index[a] < study.sweeps[a].values.size()) break;
            index[a] = 0;
            if (a == 0) return points;
        }
        if (study.sweeps.empty()) return points;
    }
}

}  // namespace rftdem::uq
