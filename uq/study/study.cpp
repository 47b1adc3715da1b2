// Study-file parsing and validation. toml++ is confined to this translation unit.
#include "uq/study/study.hpp"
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

// Error context: the file name and the line of a node, if known.
struct Context {
    std::string file;
    std::string where(const toml::source_region& src) const {
        if (src.begin.line > 0) return fmt::format("{}:{}", file, src.begin.line);
        return file;
    }
};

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

std::optional<double> as_number(const toml::node& n) {
    if (auto f = n.as_floating_point()) return f->get();
    if (auto i = n.as_integer()) return static_cast<double>(i->get());
    return std::nullopt;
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

// A bond key that the chosen law does not read, set away from its default or swept, would be
// accepted and change nothing: identical cells at the cost of distinct ones.
void validate_law_keys(const Study& s,
                       const std::function<std::string(const std::string&)>& where) {
    const auto& law =
        dem::bond_laws().at(static_cast<std::size_t>(dem::bond_law_index(s.bond.law)));
    static const Study defaults{};
    for (const auto& e : schema()) {
        if (e.key.rfind("bond.", 0) != 0 || e.key == "bond.law" || law_reads(law, e.key)) continue;
        const bool swept = std::any_of(s.sweeps.begin(), s.sweeps.end(),
                                       [&](const Sweep& w) { return w.key == e.key; });
        if (!swept && e.get(s) == e.get(defaults)) continue;
        fail(where(e.key), e.key, format_value(e.get(s)),
             fmt::format("the bond law '{}' does not read this key{}; remove it, or choose a law "
                         "that reads it",
                         s.bond.law, swept ? " (it is swept)" : ""));
    }
}

// Checks between keys. `line_of` gives the line of a key in the file (0: default).
void validate_cross(const Study& s, const std::function<std::string(const std::string&)>& where) {
    validate_law_keys(s, where);
    const auto& mc = s.monte_carlo;
    const bool targets = mc.target_strength_half_width > 0 || mc.target_modulus_half_width > 0;
    if (mc.max_realizations > 0 && mc.max_realizations < mc.realizations)
        fail(where("monte_carlo.max_realizations"), "monte_carlo.max_realizations",
             std::to_string(mc.max_realizations),
             fmt::format("below monte_carlo.realizations = {}, the first checkpoint",
                         mc.realizations));
    if (mc.max_realizations > 0 && !targets)
        fail(where("monte_carlo.max_realizations"), "monte_carlo.max_realizations",
             std::to_string(mc.max_realizations),
             "no target to stop at: set monte_carlo.target_strength_half_width and/or "
             "target_modulus_half_width");
    if (targets && mc.max_realizations == 0)
        fail(where(mc.target_strength_half_width > 0 ? "monte_carlo.target_strength_half_width"
                                                     : "monte_carlo.target_modulus_half_width"),
             mc.target_strength_half_width > 0 ? "monte_carlo.target_strength_half_width"
                                               : "monte_carlo.target_modulus_half_width",
             "", "a target needs monte_carlo.max_realizations > 0, the most a cell may run");
    if (targets && mc.realizations < 5)
        fail(where("monte_carlo.realizations"), "monte_carlo.realizations",
             std::to_string(mc.realizations),
             "the first checkpoint needs at least 5 realizations: fewer failures have no interval "
             "to judge");
    for (std::size_t i = 0; i < mc.controls.size(); ++i)
        for (std::size_t j = 0; j < i; ++j)
            if (mc.controls[i] == mc.controls[j])
                fail(where("monte_carlo.controls"), "monte_carlo.controls",
                     "\"" + mc.controls[i] + "\"",
                     "listed twice: a statistic regressed on twice explains nothing more");
    for (double r : s.output.vtk_realizations)
        if (r != std::floor(r))
            fail(where("output.vtk_realizations"), "output.vtk_realizations", format_real(r),
                 "not a realization index (a whole number)");
    const auto& sp = s.specimen;
    if (sp.radius_min_mm > sp.radius_max_mm)
        fail(where("specimen.radius_min_mm"), "specimen.radius_min_mm",
             format_real(sp.radius_min_mm),
             fmt::format("larger than specimen.radius_max_mm = {}", format_real(sp.radius_max_mm)));
    for (double d : sp.diameters_mm) {
        if (d > sp.side_mm)
            fail(where("specimen.diameters_mm"), "specimen.diameters_mm", format_real(d),
                 fmt::format("a particle of this diameter does not fit in the mother cube "
                             "(specimen.side_mm = {})",
                             format_real(sp.side_mm)));
        if (d < 2 * sp.radius_max_mm)
            fail(where("specimen.diameters_mm"), "specimen.diameters_mm", format_real(d),
                 fmt::format("smaller than one ball (2 * specimen.radius_max_mm = {})",
                             format_real(2 * sp.radius_max_mm)));
    }
    // Mean ball volume for radii uniform in [a, b]: (4/3) pi (b^4 - a^4) / (4 (b - a)).
    const double a = sp.radius_min_mm, b = sp.radius_max_mm;
    const double mean_r3 = (b > a) ? (std::pow(b, 4) - std::pow(a, 4)) / (4 * (b - a)) : a * a * a;
    const double solid = sp.ball_count * (4.0 / 3.0) * M_PI * mean_r3 / std::pow(sp.side_mm, 3);
    if (solid < 0.50)
        fail(where("specimen.side_mm"), "specimen.side_mm", format_real(sp.side_mm),
             fmt::format(
                 "{} balls of these radii would fill only {:.2g} of the cube; a dense random "
                 "packing "
                 "fills 0.55-0.66 (give a side of about {:.3g} mm for this ball count, or raise "
                 "specimen.ball_count)",
                 sp.ball_count, solid, sp.side_mm * std::cbrt(solid / 0.66)));
    if (solid > 0.70)
        fail(where("specimen.ball_count"), "specimen.ball_count", fmt::format("{}", sp.ball_count),
             fmt::format("{} balls of these radii would fill {:.2f} of the cube; a random packing "
                         "cannot exceed about 0.64-0.70",
                         sp.ball_count, solid));
    if (s.field.pointwise_variance_error < s.field.variance_error)
        fail(where("field.pointwise_variance_error"), "field.pointwise_variance_error",
             format_real(s.field.pointwise_variance_error),
             fmt::format("smaller than field.variance_error = {} (the worst point cannot beat the "
                         "mean)",
                         format_real(s.field.variance_error)));
    const auto& c = s.calibration;
    if (c.lower.size() != c.parameters.size() || c.upper.size() != c.parameters.size())
        fail(where("calibration.parameters"), "calibration.parameters", "",
             fmt::format("{} parameters but {} lower and {} upper bounds", c.parameters.size(),
                         c.lower.size(), c.upper.size()));
    for (std::size_t i = 0; i < c.parameters.size(); ++i) {
        const auto keys = split_tied_keys(c.parameters[i]);
        for (const auto& key : keys) {
            const Entry* e = find_entry(key);
            if (!e || !is_numeric_scalar(*e) || key.rfind("calibration.", 0) == 0)
                fail(where("calibration.parameters"), "calibration.parameters",
                     quote(c.parameters[i]),
                     fmt::format("'{}' is not a numeric study key{}", key,
                                 did_you_mean(key, numeric_keys())));
            if (e->kind == Kind::integer)
                fail(
                    where("calibration.parameters"), "calibration.parameters",
                    quote(c.parameters[i]),
                    fmt::format(
                        "'{}' is an integer key; a calibration varies real-valued keys only", key));
            if (keys.size() > 1 && !(get_numeric(s, key) > 0))
                fail(where("calibration.parameters"), "calibration.parameters",
                     quote(c.parameters[i]),
                     fmt::format("a tied key must be positive to move by a factor ('{}' = {})", key,
                                 format_real(get_numeric(s, key))));
        }
        if (!(c.lower[i] < c.upper[i]))
            fail(where("calibration.lower"), "calibration.lower", format_real(c.lower[i]),
                 fmt::format("not below calibration.upper = {} for '{}'", format_real(c.upper[i]),
                             c.parameters[i]));
        Study probe = s;
        set_numeric_at(probe, keys.front(), c.lower[i], where("calibration.lower"));
        set_numeric_at(probe, keys.front(), c.upper[i], where("calibration.upper"));
    }
    if (c.route == "similarity") {
        if (c.parameters.size() != 1)
            fail(where("calibration.parameters"), "calibration.parameters", "",
                 fmt::format(
                     "route 'similarity' varies one scatter variable (field.cov or field.sof_m), "
                     "not {}; the strength level is set by the similarity scaling",
                     c.parameters.size()));
        static const std::set<std::string> level{"contact.modulus_pa", "bond.modulus_pa",
                                                 "bond.tensile_strength_pa", "bond.cohesion_pa",
                                                 "loading.plate_velocity_m_per_s"};
        for (const auto& key : split_tied_keys(c.parameters.front()))
            if (level.count(key))
                fail(where("calibration.parameters"), "calibration.parameters",
                     quote(c.parameters.front()),
                     fmt::format(
                         "'{}' is set by the similarity scaling under route 'similarity'; list "
                         "a scatter variable such as field.cov, or use route = \"strengths\"",
                         key));
    }
    double previous = 0;
    for (double n : c.stage_realizations) {
        if (n != std::floor(n) || n < previous)
            fail(where("calibration.stage_realizations"), "calibration.stage_realizations",
                 format_real(n), "stages must be non-decreasing whole numbers of realizations");
        previous = n;
    }
    const double last = c.stage_realizations.back();
    const double resolvable = lsq_modulus_half_width(last);
    if (c.tolerance < resolvable) {
        const double needed = std::ceil(std::pow(1.96 * 0.98 / c.tolerance, 2));
        fail(where("calibration.tolerance"), "calibration.tolerance", format_real(c.tolerance),
             fmt::format(
                 "finer than {:.0f} realizations can resolve: the 95 % interval of the "
                 "least-squares m "
                 "is about +/-{:.0f} % there; raise the last calibration.stage_realizations to "
                 "at least {} or the tolerance to at least {:.2f}",
                 last, 100 * resolvable, needed, resolvable));
    }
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
