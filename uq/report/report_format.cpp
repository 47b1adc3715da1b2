#include "uq/report/report_format.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <map>
#include <type_traits>
#include <variant>

namespace rftdem::uq {
namespace {

// One output value: "group/name" nests one level in JSON and becomes group_name in CSV.
struct Item {
    std::string name;
    std::variant<double, std::string, bool> value;
};
using Row = std::vector<Item>;

std::string json_number(double v) {
    if (!std::isfinite(v)) return "null";
    // Shortest text that reads back to the same double.
    return fmt::format("{}", v);
}

std::string json_value(const Item& it) {
    if (const auto* d = std::get_if<double>(&it.value)) return json_number(*d);
    if (const auto* b = std::get_if<bool>(&it.value)) return *b ? "true" : "false";
    return json_string(std::get<std::string>(it.value));
}

std::string csv_value(const Item& it) {
    if (const auto* d = std::get_if<double>(&it.value))
        return std::isfinite(*d) ? fmt::format("{}", *d) : "";
    if (const auto* b = std::get_if<bool>(&it.value)) return *b ? "1" : "0";
    const std::string& s = std::get<std::string>(it.value);
    if (s.find_first_of(",\"\n\r") == std::string::npos) return s;
    std::string out = "\"";
    for (char c : s) out += c == '"' ? std::string("\"\"") : std::string(1, c);
    return out + "\"";
}

std::string json_object(const Row& row, const std::string& indent) {
    std::string out = "{";
    std::string group;
    bool first = true, first_in_group = true;
    for (const auto& it : row) {
        const auto slash = it.name.find('/');
        const std::string g = slash == std::string::npos ? "" : it.name.substr(0, slash);
        const std::string key = slash == std::string::npos ? it.name : it.name.substr(slash + 1);
        if (g != group) {
            if (!group.empty()) out += "}";
            if (!g.empty()) {
                out += fmt::format("{}\n{}  {}: {{", first ? "" : ",", indent, json_string(g));
                first = false;
                first_in_group = true;
            }
            group = g;
        }
        if (group.empty()) {
            out += fmt::format("{}\n{}  {}: {}", first ? "" : ",", indent, json_string(key),
                               json_value(it));
            first = false;
        } else {
            out += fmt::format("{}{}: {}", first_in_group ? "" : ", ", json_string(key),
                               json_value(it));
            first_in_group = false;
        }
    }
    if (!group.empty()) out += "}";
    return out + "\n" + indent + "}";
}

std::string json_array(const std::vector<Row>& rows) {
    std::string out = "[";
    for (std::size_t k = 0; k < rows.size(); ++k)
        out += (k ? ",\n    " : "\n    ") + json_object(rows[k], "    ");
    return out + (rows.empty() ? "]" : "\n  ]");
}

std::string csv(const std::vector<Row>& rows) {
    // The union of the names, in order of first appearance (cells may differ in coordinates).
    std::vector<std::string> names;
    std::map<std::string, std::size_t> index;
    for (const auto& row : rows)
        for (const auto& it : row)
            if (index.emplace(it.name, names.size()).second) names.push_back(it.name);
    std::string out;
    for (std::size_t i = 0; i < names.size(); ++i) {
        std::string n = names[i];
        for (auto& c : n) c = c == '/' ? '_' : c;
        out += (i ? "," : "") + n;
    }
    out += "\n";
    for (const auto& row : rows) {
        std::vector<std::string> cells(names.size());
        for (const auto& it : row) cells[index[it.name]] = csv_value(it);
        for (std::size_t i = 0; i < cells.size(); ++i) out += (i ? "," : "") + cells[i];
        out += "\n";
    }
    return out;
}

std::vector<Row> cell_rows(const ReportInput& in) {
    std::map<int, std::pair<int, int>> counts;  // sweep point -> (records, real failures)
    if (in.realizations)
        for (const auto& r : *in.realizations) {
            auto& c = counts[r.sweep_point];
            ++c.first;
            c.second += r.failed_by_drop ? 1 : 0;
        }
    std::vector<Row> rows;
    if (!in.cells) return rows;
    for (const auto& s : *in.cells) {
        const auto& iv = s.intervals;
        const auto c = counts[s.sweep_point];
        Row row{{"sweep_point", double(s.sweep_point)},
                {"label", s.label},
                {"diameter_m", s.diameter_m},
                {"records", double(c.first)},
                {"failures", double(s.realizations)},
                {"mean_strength_mpa", s.mean_crushing_strength_mpa},
                {"sd_strength_mpa", s.sd_crushing_strength_mpa},
                {"confidence", iv.confidence},
                {"lsq/m", s.lsq.weibull_modulus},
                {"lsq/m_lower", iv.lsq_weibull_modulus.lower},
                {"lsq/m_upper", iv.lsq_weibull_modulus.upper},
                {"lsq/sigma_c_mpa", s.lsq.characteristic_strength},
                {"lsq/sigma_c_lower_mpa", iv.lsq_characteristic_strength.lower},
                {"lsq/sigma_c_upper_mpa", iv.lsq_characteristic_strength.upper},
                {"lsq/r_squared", s.lsq.r_squared},
                {"mle/m", s.mle.weibull_modulus},
                {"mle/m_lower", iv.mle_weibull_modulus.lower},
                {"mle/m_upper", iv.mle_weibull_modulus.upper},
                {"mle/sigma_c_mpa", s.mle.characteristic_strength},
                {"mle/sigma_c_lower_mpa", iv.mle_characteristic_strength.lower},
                {"mle/sigma_c_upper_mpa", iv.mle_characteristic_strength.upper}};
        const double nan = std::nan("");
        const auto& se = s.size_effect;
        row.push_back({"size_effect/sizes", se ? double(se->sizes) : 0.0});
        row.push_back({"size_effect/slope", se ? se->slope : nan});
        row.push_back({"size_effect/slope_lower", se ? se->slope_interval.lower : nan});
        row.push_back({"size_effect/slope_upper", se ? se->slope_interval.upper : nan});
        row.push_back({"size_effect/intercept", se ? se->intercept : nan});
        row.push_back({"size_effect/r_squared", se ? se->r_squared : nan});
        for (const auto& v : s.coordinates) row.push_back({"coordinates/" + v.name, v.value});
        for (const auto& v : s.metrics) row.push_back({"metrics/" + v.name, v.value});
        rows.push_back(std::move(row));
    }
    return rows;
}

// A record's columns as report items, under their HDF5 names. 64-bit integers (seeds) do not
// fit a double: they go out as exact text.
template <class Record>
void add_fields(Row& row, const Record& r, const FieldColumns<Record>& columns) {
    columns.for_each([&](const auto& c) {
        using T = std::decay_t<decltype(c.get(r))>;
        if constexpr (std::is_same_v<T, bool>)
            row.push_back({c.name, c.get(r)});
        else if constexpr (std::is_same_v<T, std::uint64_t>)
            row.push_back({c.name, fmt::format("{}", c.get(r))});
        else
            row.push_back({c.name, static_cast<double>(c.get(r))});
    });
}

// Each row also carries its cell's coordinates (coordinates/diameter_mm and one per swept key,
// e.g. coordinates/field.cov), so that a table of crushes groups by them without a join.
std::vector<Row> realization_rows(const ReportInput& in) {
    std::vector<Row> rows;
    if (!in.realizations) return rows;
    std::map<int, const std::vector<NamedValue>*> coordinates;
    if (in.cells)
        for (const auto& c : *in.cells) coordinates[c.sweep_point] = &c.coordinates;
    for (const auto& r : *in.realizations) {
        Row row;
        add_fields(row, r, realization_columns());
        row.push_back({"breaks", double(r.breaks.size())});
        if (const auto it = coordinates.find(r.sweep_point); it != coordinates.end())
            for (const auto& v : *it->second) row.push_back({"coordinates/" + v.name, v.value});
        rows.push_back(std::move(row));
    }
    return rows;
}

}  // namespace

std::string json_string(const std::string& s) {
    std::string out = "\"";
    for (unsigned char c : s) {
        switch (c) {
            case '"':
                out += "\\\"";
                break;
            case '\\':
                out += "\\\\";
                break;
            case '\n':
                out += "\\n";
                break;
            case '\r':
                out += "\\r";
                break;
            case '\t':
                out += "\\t";
                break;
            default:
                if (c < 0x20)
                    out += fmt::format("\\u{:04x}", c);
                else
                    out += static_cast<char>(c);
        }
    }
    return out + "\"";
}

std::string report_json(const ReportInput& in) {
    std::string metrics = "{";
    if (in.study_metrics)
        for (std::size_t k = 0; k < in.study_metrics->size(); ++k)
            metrics +=
                fmt::format("{}{}: {}", k ? ", " : "", json_string((*in.study_metrics)[k].name),
                            json_number((*in.study_metrics)[k].value));
    metrics += "}";
    return fmt::format(
        "{{\n  \"file\": {},\n  \"study\": {},\n  \"rftdem_version\": {},\n  \"cells\": {},\n"
        "  \"realizations\": {},\n  \"study_metrics\": {}\n}}\n",
        json_string(in.file), json_string(in.study), json_string(in.rftdem_version),
        json_array(cell_rows(in)), json_array(realization_rows(in)), metrics);
}

std::string report_csv_cells(const ReportInput& in) { return csv(cell_rows(in)); }

std::string report_csv_breaks(const ReportInput& in) {
    std::vector<Row> rows;
    if (in.realizations)
        for (const auto& r : *in.realizations)
            for (const auto& b : r.breaks) {
                Row row{{"sweep_point", double(r.sweep_point)},
                        {"realization", double(r.realization)}};
                add_fields(row, b, break_columns());
                rows.push_back(std::move(row));
            }
    return csv(rows);
}

std::string crack_table(const std::vector<RealizationRecord>& records,
                        const std::vector<SweepPointSummary>& cells) {
    bool any = false;
    for (const auto& r : records) any = any || !r.breaks.empty();
    if (!any) return "";
    std::string out = fmt::format("{:<36} {:>6} {:>10} {:>9} {:>11} {:>12} {:>12} {:>9}\n",
                                  "crack record", "crushes", "breaks/run", "tension", "c broken",
                                  "c first 10%", "first/peak", "r/(d/2)");
    for (const auto& cell : cells) {
        int runs = 0;
        double breaks = 0, tension = 0, c_all = 0, c_first = 0, n_first = 0, ratio = 0, radius = 0;
        int n_ratio = 0;
        for (const auto& r : records) {
            if (r.sweep_point != cell.sweep_point || r.breaks.empty()) continue;
            ++runs;
            const std::size_t first = std::max<std::size_t>(1, r.breaks.size() / 10);
            for (std::size_t i = 0; i < r.breaks.size(); ++i) {
                const auto& b = r.breaks[i];
                breaks += 1;
                tension += b.tension ? 1 : 0;
                c_all += b.coefficient;
                radius +=
                    std::sqrt(b.x_m * b.x_m + b.y_m * b.y_m + b.z_m * b.z_m) / (0.5 * r.diameter_m);
                if (i < first) c_first += b.coefficient, n_first += 1;
            }
            if (r.displacement_at_peak_m > 0) {
                ratio += r.breaks.front().plate_displacement_m / r.displacement_at_peak_m;
                ++n_ratio;
            }
        }
        if (runs == 0) continue;
        out += fmt::format(
            "{:<36} {:>6} {:>10.0f} {:>8.0f}% {:>11.3f} {:>12.3f} {:>12.2f} {:>9.2f}\n",
            cell.label.size() > 36 ? cell.label.substr(0, 33) + "..." : cell.label, runs,
            breaks / runs, 100 * tension / breaks, c_all / breaks, c_first / n_first,
            n_ratio ? ratio / n_ratio : std::nan(""), radius / breaks);
    }
    out +=
        "(c: the broken bonds' mean field coefficient, all bonds' mean is 1; first/peak: plate "
        "travel at the "
        "first break over that at the peak force)\n";
    return out;
}
std::string report_csv_realizations(const ReportInput& in) { return csv(realization_rows(in)); }

}  // namespace rftdem::uq
