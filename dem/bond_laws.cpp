// The bond laws a study can name (bond.law). A new law: its file pair, and one line here.
#include <stdexcept>
#include <string_view>

#include "dem/bond_law.hpp"
#include "dem/defaults.hpp"
#include "dem/contact_bond.hpp"
#include "dem/parallel_bond.hpp"

namespace rftdem::dem {

const std::vector<BondLawEntry>& bond_laws() {
    static const std::vector<BondLawEntry> table = [] {
        std::vector<BondLawEntry> t{
            {"parallel_bond",
             "PFC's parallel bond: a cemented disc carrying forces and moments, beside the linear "
             "contact",
             &make_parallel_bond_law,
             {"modulus_pa", "stiffness_ratio", "radius_multiplier", "moment_contribution",
              "tensile_strength_pa", "cohesion_pa", "friction_angle_deg"},
             &parallel_bond_settings},
            {"contact_bond",
             "PFC's linear contact bond: point springs in tension and compression, force "
             "strengths, "
             "no moments",
             &make_contact_bond_law,
             {"modulus_pa", "stiffness_ratio", "radius_multiplier", "tensile_strength_pa",
              "cohesion_pa", "friction_angle_deg"},
             &contact_bond_settings},
        };
        // Index 0 is the default a bond gets (BondSpec::law) and the study's bond.law.
        if (std::string_view(t.front().name) != defaults::bond_law)
            throw std::logic_error("the default bond law must come first in the table");
        return t;
    }();
    return table;
}

int bond_law_index(std::string_view name) {
    const auto& laws = bond_laws();
    for (std::size_t i = 0; i < laws.size(); ++i)
        if (name == laws[i].name) return static_cast<int>(i);
    std::string known;
    for (const auto& law : laws) known += std::string(known.empty() ? "" : ", ") + law.name;
    throw std::invalid_argument("unknown bond law '" + std::string(name) + "' (known: " + known +
                                ")");
}

double law_setting(const std::vector<LawSetting>& declared, const LawSettings& settings,
                   const std::string& key) {
    for (const auto& d : declared) {
        if (d.key != key) continue;
        const auto it = settings.find(key);
        if (it == settings.end()) return d.choices.empty() ? d.default_value : 0.0;
        const double v = it->second;
        const bool ok = d.choices.empty() ? (v >= d.min && v <= d.max)
                                          : (v >= 0 && v < static_cast<double>(d.choices.size()) &&
                                             v == static_cast<double>(static_cast<int>(v)));
        if (!ok)
            throw std::invalid_argument("bond law setting '" + key +
                                        "' out of range: " + std::to_string(v));
        return v;
    }
    throw std::invalid_argument("no bond law setting '" + key + "'");
}

std::vector<std::string> bond_law_names() {
    std::vector<std::string> names;
    for (const auto& law : bond_laws()) names.emplace_back(law.name);
    return names;
}

}  // namespace rftdem::dem
