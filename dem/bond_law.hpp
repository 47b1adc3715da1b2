#pragma once
// Bond laws as plug-ins. A law is one file pair (dem/<law>.hpp/.cpp) with a scalar reference
// form of the law (one bond, for the tests) and a batched kernel behind the BondLaw interface
// (all of a scene's intact bonds of that law at once, called once per step: no virtual call per
// bond), plus one line in the table of dem/bond_laws.cpp. A scene builds only the laws its
// bonds use; a study names its law by `bond.law` (docs/model.md 2).
#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <string_view>
#include <stdexcept>
#include <vector>

#include "dem/defaults.hpp"
#include "dem/linear_contact.hpp"
#include "dem/vec3.hpp"

namespace rftdem::dem {

// What a bond needs beyond its two balls (one entry of the per-bond arrays). A law reads the
// fields it uses (docs/model.md 2).
struct BondSpec {
    double modulus_pa = defaults::bond_modulus_pa, stiffness_ratio = defaults::bond_stiffness_ratio;
    double radius_multiplier = defaults::bond_radius_multiplier,
           moment_factor = defaults::moment_contribution;
    double tensile_strength_pa = defaults::bond_tensile_strength_pa,
           cohesion_pa = defaults::bond_cohesion_pa;
    double friction_angle_rad = defaults::bond_friction_angle_rad;
    int law = 0;  // index in bond_laws(): 0 is defaults::bond_law
};

// The forces a bond carries (on ball B; tension positive). Laws without moments leave them 0.
struct BondState {
    double normal_force_n = 0;
    Vec3 shear_force;
    double twist_moment_nm = 0;  // along the normal
    Vec3 bending_moment;
    Vec3 normal;  // unit A -> B of the last update
};

// A bond's springs and strengths, for queries and tests (0 where a law has no such spring).
struct BondConstants {
    double normal_stiffness_n_per_m = 0, shear_stiffness_n_per_m = 0;
    double bending_stiffness_nm_per_rad = 0, twist_stiffness_nm_per_rad = 0;
    double rest_distance_m = 0, radius_m = 0, area_m2 = 0;
    double tensile_strength_pa = 0, cohesion_pa = 0, tan_friction = 0;
};

// Whether a law's kernel asks for its next block of bonds ahead of use (software prefetch).
// Never changes a number: only when the memory is read. automatic: the kernel times itself both
// ways now and then and keeps the faster (a particle whose bonds outgrow the cache gains, one
// whose bonds stay in it would lose by the extra instructions).
enum class BondPrefetch { automatic, on, off };

class BondLaw {
  public:
    virtual ~BondLaw() = default;

    // Laws without a blocked kernel ignore it.
    virtual void set_prefetch(BondPrefetch) {}

    // Adds the bond `id` (the scene's index) between balls a and b whose centres are now
    // rest_distance_m apart along `normal`; `contact` is the pair's linear contact.
    virtual void add(int id, int a, int b, double ra, double rb, double rest_distance_m,
                     const Vec3& normal, const BondSpec& spec,
                     const LinearContact::Params& contact) = 0;

    // The intact bonds, in slots 0 .. size() - 1.
    virtual std::size_t size() const = 0;
    // Their balls and their indices in the scene, as arrays of size() (valid until the next add
    // or remove_failed): one call per law rather than one per bond.
    virtual const int* balls_a() const = 0;
    virtual const int* balls_b() const = 0;
    virtual const int* ids() const = 0;

    // One step: pos, vel, spin, force, torque are interleaved xyz per ball. Adds the forces and
    // torques of the intact bonds (and of whatever the law carries with them) to force/torque;
    // returns how many failed this step (failures()[slot] != 0; their bond forces not applied).
    virtual int update_all(const double* pos, const double* vel, const double* spin, double dt,
                           double* force, double* torque) = 0;
    // The same step adding into padded sums (dem/padded_sums.hpp: four doubles a ball) of every
    // ball of the scene, for a law that adds_padded(): the scene then keeps one padded sum for
    // all its laws and its contacts and walls, which the step's last loop takes. The same
    // numbers either way. The scene turns it
    // off with set_padded_sums(false) (a law that has it then adds into the balls' arrays
    // component by component).
    virtual bool adds_padded() const { return false; }
    virtual void set_padded_sums(bool) {}
    virtual int update_all_padded(const double* /*pos*/, const double* /*vel*/,
                                  const double* /*spin*/, double /*dt*/, double* /*force4*/,
                                  double* /*torque4*/) {
        throw std::logic_error("BondLaw::update_all_padded: the law has no padded sums");
    }
    // this step, by slot (an array of size()): 0 none, 1 tension, 2 shear
    virtual const std::uint8_t* failures() const = 0;
    // Drops the failed slots and keeps the order of the rest: the slots before the first failed
    // one keep their index.
    virtual void remove_failed() = 0;

    // The forces of the bond in `slot` at centre distance distance_m.
    virtual BondState state(std::size_t slot, double distance_m) const = 0;
    virtual BondConstants constants(int id) const = 0;
    // `sum` plus the elastic energy of each intact bond and whatever the law carries with it,
    // added slot by slot in slot order (one call per law: no virtual call per bond).
    virtual double add_strain_energy(const std::vector<Vec3>& position, double sum) const = 0;
    // Adds each intact bond's translational and rotational stiffness to its two balls (the time
    // step, docs/model.md 3).
    virtual void add_stiffness(const std::vector<Vec3>& position, const std::vector<double>& radius,
                               std::vector<double>& translational,
                               std::vector<double>& rotational) const = 0;

    // What the pair becomes when the bond breaks: a linear contact with these parameters and
    // this shear force, from the contact point position[a] + normal (d/2 + this).
    virtual LinearContact::Params contact_params(std::size_t slot) const = 0;
    virtual Vec3 contact_shear_force(std::size_t slot) const = 0;
    virtual double half_radius_difference(std::size_t slot) const = 0;
};

// A setting of a law as a whole (one value for every bond of the scene), declared by the law
// in its own file: the study key bond.<key>, its meaning and its values. The schema is built
// from these declarations, so a new setting is an edit of the law's file pair alone.
struct LawSetting {
    std::string key;      // bond.<key> in a study
    std::string unit;     // "-" for a choice
    std::string meaning;  // one line, for the schema and the README table
    // A choice: the names, the first the default; the value is the index of the name.
    std::vector<std::string> choices;
    // A real setting (no choices): its default and the closed interval it must lie in.
    double default_value = 0, min = 0, max = 0;
};

// The values of a law's settings, by key (a choice by the index of its name). A key missing
// here takes the declared default.
using LawSettings = std::map<std::string, double>;

// The value of `key` in `settings`, else its declared default; throws std::invalid_argument
// for a key the declarations do not have or a value outside its range.
double law_setting(const std::vector<LawSetting>& declared, const LawSettings& settings,
                   const std::string& key);

struct BondLawEntry {
    const char* name;         // the study's bond.law
    const char* description;  // one line, for the schema
    std::unique_ptr<BondLaw> (*make)(const LawSettings&);
    // The study keys (bond.<name>) whose BondSpec fields the law reads; the schema lists, for
    // each bond key, the laws that read it.
    std::vector<std::string> parameters;
    // The law's own settings (declared in its file pair).
    const std::vector<LawSetting>& (*settings)();
};

// The table of laws (dem/bond_laws.cpp); index 0 is the default.
const std::vector<BondLawEntry>& bond_laws();
// The index of a law by name; throws std::invalid_argument naming the known ones.
int bond_law_index(std::string_view name);
std::vector<std::string> bond_law_names();

}  // namespace rftdem::dem
