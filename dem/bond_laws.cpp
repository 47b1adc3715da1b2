// The bond laws a study can name (bond.law). A new law: its file pair, and one line here.
#include <stdexcept>

#include "dem/bond_law.hpp"
#include "dem/contact_bond.hpp"
#include "dem/parallel_bond.hpp"

namespace rftdem::dem {

const std::vector<BondLawEntry>& bond_laws() {
    static const std::vector<BondLawEntry> table{
        {"parallel_bond",
         "PFC's parallel bond: a cemented disc carrying forces and moments, beside the linear "
         "contact",
         &make_parallel_bond_law,
         {"modulus_pa", "stiffness_ratio", "radius_multiplier", "moment_contribution",
          "tensile_strength_pa", "cohesion_pa", "friction_angle_deg"}},
        {"contact_bond",
         "PFC's linear contact bond: point springs in tension and compression, force strengths, "
         "no moments",
         &make_contact_bond_law,
         {"modulus_pa", "stiffness_ratio", "radius_multiplier", "tensile_strength_pa",
          "cohesion_pa", "friction_angle_deg"}},
    };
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

std::vector<std::string> bond_law_names() {
    std::vector<std::string> names;
    for (const auto& law : bond_laws()) names.emplace_back(law.name);
    return names;
}

}  // namespace rftdem::dem
