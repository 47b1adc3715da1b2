#pragma once
// The DEM engine: spheres, bonds (of the laws in dem/bond_laws.cpp), linear contacts and rigid
// plane walls,
// advanced by velocity Verlet with local non-viscous damping (docs/model.md 2-3).
// Per-ball data is one flat array per quantity; the step loop has no virtual call
// and does not allocate (except when the neighbour list is rebuilt).
#include <cstdint>
#include <memory>
#include <limits>
#include <vector>

#include "dem/bond_law.hpp"
#include "dem/defaults.hpp"
#include "dem/linear_contact.hpp"
#include "dem/padded_sums.hpp"
#include "dem/vec3.hpp"

namespace rftdem::dem {

struct ContactSettings {
    double ball_modulus_pa = defaults::ball_modulus_pa;
    double ball_stiffness_ratio = defaults::ball_stiffness_ratio;
    double friction_coefficient = defaults::friction_coefficient;
    double local_damping = defaults::local_damping;  // docs/model.md 3: beta
};

// Fixed: the velocity (or spin) is prescribed and forces do not change it.
enum BallFlag : std::uint8_t { kFixTranslation = 1, kFixRotation = 2 };

struct Wall {
    Vec3 point, normal, velocity;  // normal points towards the balls
    Vec3 force_on_wall;            // sum of the ball contact forces on it, this step
};

struct BondEvent {
    std::int64_t step;
    double time_s;
    Vec3 position;
    bool tension;
    int bond;  // index in the order the bonds were added
};

class Scene {
  public:
    explicit Scene(const ContactSettings& settings = {});

    int add_ball(const Vec3& position, double radius_m, double density_kg_m3);
    // A constant force on a ball (N), in every step from the next on (0 unless set).
    void set_external_force(int ball, const Vec3& force_n);
    const Vec3& external_force(int ball) const { return external_force_.at(ball); }
    // The settings of the bond laws as a whole (each law reads its own keys; defaults where a
    // key is missing). Before the first add_bond.
    void set_bond_law_settings(const LawSettings& settings);
    // Whether the bond kernels prefetch (dem/bond_law.hpp; the same results every way).
    void set_bond_prefetch(BondPrefetch mode);
    // Whether the forces are summed in padded sums (dem/padded_sums.hpp) where the build and
    // every bond law of the scene have them: on by default, the same results either way. (The
    // step's kinetic energy and damping sums, which only the crush's energy checks read, are
    // then added a chunk of balls at a time: the same to the last few bits.)
    void set_padded_sums(bool on);
    // The rest distance is the current centre distance.
    int add_bond(int a, int b, const BondSpec& spec);
    int add_wall(const Vec3& point, const Vec3& normal, const Vec3& velocity = {});

    // Time step: fixed (if > 0) or safety * critical_time_step(), refreshed whenever
    // the neighbour list is rebuilt and every 256 steps.
    void set_time_step_safety(double s) { safety_ = s; }
    void set_fixed_time_step(double dt_s) { fixed_dt_ = dt_s; }
    // min over balls of sqrt(m/K_t) and sqrt(I/K_r), K summed over the intact bonds
    // (their own per-bond stiffnesses) and the touching pairs and walls (docs/model.md 3).
    double critical_time_step() const;
    double time_step() const { return dt_; }

    // Builds the neighbour list, time step and initial forces (step() calls it if needed).
    void initialize() {
        if (!prepared_) prepare();
    }
    void step();
    void run(std::int64_t steps) {
        for (std::int64_t i = 0; i < steps; ++i) step();
    }

    double kinetic_energy() const;
    // Kinetic energy after the last step, computed by the step itself (no extra pass).
    double last_kinetic_energy() const { return kinetic_energy_; }
    // Energy removed by the local damping since the start (docs/model.md 3), summed by the
    // step itself: the scheme's discrete work, beta |F| sign(v(t+dt/2)) v(t+dt) dt per free
    // component, with F at t+dt. With the plate work it closes the energy balance. Summed only
    // after track_damping_dissipation(true) (it costs a reduction per step); NaN otherwise.
    double damping_dissipation() const {
        return track_dissipation_ ? damping_dissipation_ : std::numeric_limits<double>::quiet_NaN();
    }
    // Sums damping_dissipation() from the next step on (from 0 if no step was taken yet).
    void track_damping_dissipation(bool on) { track_dissipation_ = on; }
    // The same loss with the half-step velocity in place of the displacement: beta |F| |v| dt
    // summed over the free components. A stable run's modes change their velocity little
    // within a step, so it stays within a few per cent of the loss (4 % of the energy in
    // tests/dem/test_energy.cpp); a time step beyond the stability limit drives modes whose
    // velocity reverses every step at growing amplitude, and this sum grows with them while
    // the true loss need not (the damping then pumps about as much as it removes). The crush's
    // instability check counts it as the loss.
    double damping_activity() const { return damping_activity_; }
    double strain_energy() const;  // bonds + linear contacts (elastic part)

    std::size_t ball_count() const { return position.size(); }
    std::size_t bond_count() const { return bond_a_.size(); }
    std::size_t intact_bond_count() const;
    bool bond_intact(int k) const { return slot_of_[k] >= 0; }
    // The current state of bond k (its state at the step it broke, if broken).
    BondState bond_state(int k) const {
        return slot_of_[k] >= 0
                   ? laws_[law_of_[k]]->state(static_cast<std::size_t>(slot_of_[k]),
                                              norm(position[bond_b_[k]] - position[bond_a_[k]]))
                   : broken_state_[k];
    }
    BondConstants bond_params(int k) const { return laws_[law_of_[k]]->constants(k); }
    int bond_law(int k) const { return law_of_[k]; }  // index in bond_laws()
    int bond_ball_a(int k) const { return bond_a_[k]; }
    int bond_ball_b(int k) const { return bond_b_[k]; }
    std::size_t neighbour_pair_count() const { return pairs_.size(); }
    // The touching ball-ball contacts that carry no bond (a bonded pair's contact acts inside its
    // bond law), for output: the pairs, F_n = k_n x overlap and |F_s| (N) of the last step.
    struct ContactForces {
        std::vector<std::int64_t> a, b;
        std::vector<double> normal_n, shear_n;
    };
    ContactForces contact_forces() const;
    bool wall_contact_sliding(int wall, int ball) const;
    const Vec3& wall_shear_force(int wall, int ball) const { return wall_shear_[wall][ball]; }

    std::int64_t steps_done() const { return step_; }
    double time_s() const { return time_; }
    std::int64_t neighbour_rebuilds() const { return rebuilds_; }
    // Times spent in each phase when profiling is on (seconds).
    struct Profile {
        double bonds = 0, contacts = 0, walls = 0, search = 0, integration = 0;
    };
    void set_profiling(bool on) { profiling_ = on; }
    const Profile& profile() const { return profile_; }

    // Per-ball arrays, public for the crush test, VTK output and the tests.
    // force and torque: the sums of the last step (written by its last loop).
    std::vector<Vec3> position, velocity, spin, force, torque;
    std::vector<double> radius, mass, inertia;
    std::vector<std::uint8_t> flags;
    std::vector<Wall> walls;
    std::vector<BondEvent> breaks;
    double skin_m = -1;  // Verlet skin; default 0.1 * min radius

  private:
    void prepare();  // see initialize()
    void rebuild_neighbours();
    void refresh_time_step();
    void compute_forces(double increment_dt_s);
    void refresh_ball_factors();  // per-component inverse masses (0 where fixed)
    // Balls first .. first + count - 1 of the padded sums into force and torque, each record
    // restarted for the next step (the external force, torque +0); the caller that has taken
    // every ball sets sums_restarted_.
    void take_padded_sums(std::size_t first, std::size_t count);
    template <bool kExactLoss, bool kAnyFixed>
    void finish_step();  // the step's last loop: damped kick, energies

    ContactSettings settings_;
    static constexpr std::int64_t kTimeStepRefreshSteps = 256;
    // Balls per chunk of the step's last loop when it takes padded sums: a multiple of the eight
    // the conversion takes at a time, and a chunk's sums stay in the level-1 cache.
    static constexpr std::size_t kFinishChunk = 256;
    double kinetic_energy_ = 0, damping_dissipation_ = 0, damping_activity_ = 0;
    double safety_ = defaults::time_step_safety, fixed_dt_ = 0, dt_ = 0, time_ = 0, min_radius_ = 0;
    std::int64_t step_ = 0, rebuilds_ = 0;
    bool prepared_ = false, profiling_ = false, track_dissipation_ = false;
    bool any_fixed_ = false;  // some ball component has prescribed motion
    Profile profile_;

    std::vector<double> density_;
    std::vector<Vec3> acceleration_, angular_acceleration_, reference_position_;
    std::vector<Vec3> wall_reference_point_;
    // bonds: every bond as added (its balls, its law, its slot in the law's batch, -1 once
    // broken); each law used holds its intact bonds (laws_[i]: bond_laws()[i], or null)
    std::vector<int> bond_a_, bond_b_, slot_of_, law_of_;
    std::vector<BondState> broken_state_;
    std::vector<std::unique_ptr<BondLaw>> laws_;
    LawSettings law_settings_;
    BondPrefetch bond_prefetch_ = BondPrefetch::automatic;
    bool padded_sums_ = true;
    // The step's sums when every law adds padded (compute_forces): the laws', the contacts' and
    // the walls' forces, taken into force/torque by the step's last loop, which restarts them.
    PaddedSums force4_, torque4_;
    bool sums_padded_ = false;     // this step's sums are in force4_/torque4_
    bool sums_restarted_ = false;  // force4_/torque4_ hold the next step's starting values
    bool any_external_force_ = false;
    std::vector<Vec3> external_force_;
    LinearContact::Batch pairs_, pairs_scratch_;
    std::vector<LinearContact::Params> wall_params_;  // per ball
    std::vector<std::vector<int>> wall_candidates_;
    std::vector<std::vector<Vec3>> wall_shear_;
    std::vector<std::vector<std::uint8_t>> wall_sliding_;
    std::vector<int> cell_head_, cell_next_, partners_scratch_, bond_partner_start_, bond_partner_;
    struct PendingPair {
        int a, b;
        LinearContact::Params params;
        Vec3 shear_force, normal;
        double touching;
    };
    std::vector<PendingPair> pending_pairs_;
    bool pairs_unsorted_ = false;
    std::vector<std::uint8_t> flags_seen_;
    std::vector<double> inverse_mass_, inverse_inertia_, mass3_, inertia3_;
    mutable std::vector<double> stiffness_scratch_t_, stiffness_scratch_r_;
};

}  // namespace rftdem::dem
