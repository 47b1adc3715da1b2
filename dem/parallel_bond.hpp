#pragma once
// docs/model.md 2, parallel bond (PFC conventions), in parallel with the linear contact.
//   R = lambda min(R_A,R_B), A = pi R^2, I = pi R^4/4, J = pi R^4/2, L = R_A + R_B
//   k_n = E / L (Pa/m), k_s = k_n / k_r
//   dF_n = k_n A dU_n, dF_s = -k_s A dU_s, dM_t = -k_s J dtheta_t, dM_b = -k_n I dtheta_b
//   sigma = F_n/A + beta |M_b| R / I (tension positive), tau = |F_s|/A + beta |M_t| R / J
//   break in tension if sigma > sigma_c, else in shear if tau > c - sigma_s tan(phi), with
//   sigma_s = F_n/A, the average normal stress over the bond's cross-section (PFC's linear
//   parallel bond; bond.shear_normal_stress = "average"), or sigma_s = sigma, the peak stress
//   at the periphery with the bending term ("peak", the reading rftdem had before).
//   L = R_A + R_B (PFC's deformability; bond.stiffness_length = "radii_sum"), or the centre
//   distance when the bond formed ("distance").
// F_n is kept in total form k_n A (d - d0): since dU_n = (v_B - v_A).n dt exactly (the
// spin terms have no normal component), this is the sum of the increments without
// round-off drift. F_s and M_b are carried with the contact plane every step
// (carry_tangential), so a rigid motion creates no bond force.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <iterator>
#include <new>
#include <numbers>
#include <stdexcept>
#include <vector>

#include "dem/bond_law.hpp"
#include "dem/linear_contact.hpp"
#include "dem/padded_sums.hpp"
#include "dem/vec3.hpp"

namespace rftdem::dem {

// Chooses, by the kernel's own times, whether it prefetches (BondPrefetch::automatic). Every
// kPeriod calls it runs kTrials calls each way, alternating, and then keeps prefetching for the
// rest of the period only if its median time is below (1 - kMargin) of the median without: the
// cache a process gets on a shared machine changes from minute to minute, and a prefetch that
// does not pay costs its instructions. The trials run kTrials of every kPeriod calls (0.4 %)
// at the slower setting; only they are timed.
class PrefetchChoice {
  public:
    static constexpr std::int64_t kPeriod = 4096;
    static constexpr int kTrials = 16;
    static constexpr double kMargin = 0.03;

    // Whether the next call is a trial (the only ones took() needs the time of).
    bool trial() const { return call_ % kPeriod < 2 * kTrials; }
    // Whether the next call prefetches.
    bool next() const {
        const std::int64_t phase = call_ % kPeriod;
        return phase < 2 * kTrials ? phase % 2 == 0 : chosen_;
    }
    // The seconds the call that next() described took (any value outside the trials).
    void took(double seconds) {
        const std::int64_t phase = call_ % kPeriod;
        if (phase < 2 * kTrials) {
            (phase % 2 == 0 ? on_ : off_)[phase / 2] = seconds;
            if (phase == 2 * kTrials - 1) chosen_ = median(on_) < (1 - kMargin) * median(off_);
        }
        ++call_;
    }
    bool chosen() const { return chosen_; }  // the choice of the last trials

  private:
    static double median(const double (&t)[kTrials]) {
        double s[kTrials];
        std::copy(std::begin(t), std::end(t), s);
        std::nth_element(s, s + kTrials / 2, s + kTrials);
        return s[kTrials / 2];
    }
    std::int64_t call_ = 0;
    bool chosen_ = false;
    double on_[kTrials] = {}, off_[kTrials] = {};
};

// The law's entry in dem/bond_laws.cpp: the Batch kernel behind the BondLaw interface, and the
// law's own settings (bond.shear_normal_stress, bond.stiffness_length).
std::unique_ptr<BondLaw> make_parallel_bond_law(const LawSettings& settings);
const std::vector<LawSetting>& parallel_bond_settings();

// The readings of the law that hold for every bond of a scene (docs/model.md 2).
struct ParallelBondSettings {
    enum class ShearNormalStress { average, peak };      // sigma_s in tau_c = c - sigma_s tan(phi)
    enum class StiffnessLength { radii_sum, distance };  // L in k_n = E / L
    ShearNormalStress shear_normal_stress = ShearNormalStress::average;
    StiffnessLength stiffness_length = StiffnessLength::radii_sum;
    // From a study's values (the declared defaults where a key is missing).
    static ParallelBondSettings from(const LawSettings& values);
};

struct ParallelBond {
    using Settings = ParallelBondSettings;
    using ShearNormalStress = Settings::ShearNormalStress;
    using StiffnessLength = Settings::StiffnessLength;

    struct Params {
        double normal_stiffness_n_per_m;      // k_n A
        double shear_stiffness_n_per_m;       // k_s A
        double bending_stiffness_nm_per_rad;  // k_n I
        double twist_stiffness_nm_per_rad;    // k_s J
        double rest_distance_m;               // centre distance when the bond formed
        double radius_m, area_m2, inertia_m4, polar_m4;
        double tensile_strength_pa, cohesion_pa, tan_friction, moment_factor;
        bool peak_stress_in_shear;  // sigma_s = sigma (else F_n/A)
        // precomputed for the step loop: 1/A, beta R/I, beta R/J
        double inverse_area_per_m2, bending_stress_per_nm, twist_stress_per_nm;
    };
    using State = BondState;  // on ball B, tension positive
    struct Stiffness {
        double translational_n_per_m, rotational_nm_per_rad;
    };
    enum class Failure { none, tension, shear };

    static Params make(double ra, double rb, double rest_distance_m, double modulus_pa,
                       double stiffness_ratio, double radius_multiplier, double moment_factor,
                       double tensile_strength_pa, double cohesion_pa, double friction_angle_rad,
                       const Settings& settings = Settings{}) {
        Params p{};
        const double r = radius_multiplier * std::min(ra, rb);
        p.radius_m = r;
        p.area_m2 = std::numbers::pi * r * r;
        p.inertia_m4 = std::numbers::pi * r * r * r * r / 4.0;
        p.polar_m4 = 2.0 * p.inertia_m4;
        // docs/model.md 2: k_n = E/L, per unit area
        const double length =
            settings.stiffness_length == StiffnessLength::radii_sum ? ra + rb : rest_distance_m;
        const double kn = modulus_pa / length;
        const double ks = kn / stiffness_ratio;
        p.normal_stiffness_n_per_m = kn * p.area_m2;
        p.shear_stiffness_n_per_m = ks * p.area_m2;
        p.bending_stiffness_nm_per_rad = kn * p.inertia_m4;
        p.twist_stiffness_nm_per_rad = ks * p.polar_m4;
        p.rest_distance_m = rest_distance_m;
        p.tensile_strength_pa = tensile_strength_pa;
        p.cohesion_pa = cohesion_pa;
        p.tan_friction = std::tan(friction_angle_rad);
        p.moment_factor = moment_factor;
        p.peak_stress_in_shear = settings.shear_normal_stress == ShearNormalStress::peak;
        p.inverse_area_per_m2 = 1.0 / p.area_m2;
        p.bending_stress_per_nm = moment_factor * r / p.inertia_m4;
        p.twist_stress_per_nm = moment_factor * r / p.polar_m4;
        return p;
    }

    static Stiffness stiffness(const Params& p) {
        return {p.normal_stiffness_n_per_m + p.shear_stiffness_n_per_m,
                p.bending_stiffness_nm_per_rad + p.twist_stiffness_nm_per_rad};
    }

    // n: current unit normal A->B, distance_m: |x_B - x_A|, shear_increment_m: tangential
    // relative displacement of B at the contact point this step, rotation_increment:
    // (omega_B - omega_A) dt, twist_rad: mean spin about n times dt.
    static void update(const Params& p, State& s, const Vec3& n, double distance_m,
                       const Vec3& shear_increment_m, const Vec3& rotation_increment,
                       double twist_rad) {
        carry_tangential_pair(s.shear_force, s.bending_moment, s.normal, n, twist_rad);
        s.normal = n;
        s.normal_force_n = p.normal_stiffness_n_per_m * (distance_m - p.rest_distance_m);
        s.shear_force -= shear_increment_m * p.shear_stiffness_n_per_m;
        const double twist_increment = dot(rotation_increment, n);
        s.twist_moment_nm -= p.twist_stiffness_nm_per_rad * twist_increment;
        s.bending_moment -=
            (rotation_increment - n * twist_increment) * p.bending_stiffness_nm_per_rad;
    }

    static double normal_stress(const Params& p, const State& s) {
        return s.normal_force_n * p.inverse_area_per_m2 +
               p.bending_stress_per_nm * std::sqrt(norm2(s.bending_moment));
    }
    static double shear_stress(const Params& p, const State& s) {
        return std::sqrt(norm2(s.shear_force)) * p.inverse_area_per_m2 +
               p.twist_stress_per_nm * std::abs(s.twist_moment_nm);
    }
    static Failure failure(const Params& p, const State& s) {
        const double sigma = normal_stress(p, s);
        if (sigma > p.tensile_strength_pa) return Failure::tension;
        // docs/model.md 2: tau_c = c - sigma_s tan(phi), compression (sigma_s < 0) raises it
        const double sigma_s =
            p.peak_stress_in_shear ? sigma : s.normal_force_n * p.inverse_area_per_m2;
        if (shear_stress(p, s) > p.cohesion_pa - sigma_s * p.tan_friction) return Failure::shear;
        return Failure::none;
    }

    // ---- The step-loop kernel: all intact bonds at once, structure of arrays. ----
    // One slot per intact bond; the loop has no branch the compiler cannot turn into a
    // blend, so GCC auto-vectorises it (gathers of the ball data).
    struct Batch {
        // Slots are processed in blocks of kBlock; each block holds all its fields
        // contiguously (block-major "array of structures of arrays"), so the kernel reads
        // and writes one sequential stream instead of one per field.
        static constexpr int kBlock = 128;
        // fields lie kStride doubles apart: one cache line more than a block, so the fields
        // of a slot do not all fall into the same few L1 sets (a 1 KiB stride would)
        static constexpr int kStride = kBlock + 8;
        enum Field : int {
            // parameters. Bending and twist stiffness follow as k_n A R^2/4 and k_s A R^2/2
            // (one field quarter_r2 = R^2/4); the twist stress factor beta R / J is
            // bend_stress / 2 (J = 2 I).
            kKn,
            kKs,
            kQuarterR2,
            kRest,
            kHalfRadiusDifference,
            kInvArea,
            kBendStress,
            kTensile,
            kCohesion,
            kTanPhi,
            // state (the normal force is not stored: in total form it follows from the
            // distance, see state())
            kFsx,
            kFsy,
            kFsz,
            kMt,
            kMbx,
            kMby,
            kMbz,
            kNx,
            kNy,
            kNz,
            // the pair's linear contact, which acts in parallel in compression (docs/model.md 2):
            // computed here on the bond's kinematics, so a bonded pair is visited once. Its
            // shear force is zero whenever the pair did not touch in the last step, so no
            // touching flag is needed.
            kCkn,
            kCsum,
            kCfsx,
            kCfsy,
            kCfsz,
            kFields
        };
        std::vector<int> a, b, id;         // balls and the bond's index in the scene
        std::vector<std::int64_t> a3, b3;  // 3 a, 3 b: 64-bit offsets into the xyz arrays (keeps
                                           // the kernel at one vector width)
        std::vector<double, CacheAligned<double>> data;  // field f of slot k at offset(f, k)
        // shared by every bonded pair (one ball stiffness ratio and friction per scene)
        double contact_shear_per_normal = 0, contact_friction = 0;
        // the law's reading of sigma_s (Settings), one for every bond of the batch
        bool peak_stress_in_shear = false;
        // per-step output: failure (0 none, 1 tension, 2 shear)
        std::vector<std::uint8_t> failure;
        bool failure_flags_set = false;  // a nonzero flag may be left from the last step
        // Where the build has AVX2 or AVX-512, update_all scatters into sums of force and torque
        // padded to four doubles per ball (its scratch, meaningless between steps) for the
        // balls 0 to ball_count - 1 (1 + the largest ball of any bond pushed); false: the
        // plain scatter into the balls' arrays. The same numbers either way.
        // (update_all_padded adds into the caller's padded sums and ignores the flag.)
        bool padded_scatter = true;
        int ball_count = 0;
        PaddedSums force4, torque4;

        std::size_t size() const { return a.size(); }
        static std::size_t offset(int f, std::size_t k) {
            return (k / kBlock) * (kFields * kStride) + static_cast<std::size_t>(f) * kStride +
                   k % kBlock;
        }
        double& at(int f, std::size_t k) { return data[offset(f, k)]; }
        double at(int f, std::size_t k) const { return data[offset(f, k)]; }
        double* block(std::size_t base) {
            return data.data() + (base / kBlock) * (kFields * kStride);
        }

        void push(int ball_a, int ball_b, int bond_id, double radius_a, double radius_b,
                  const Params& p, const State& s, const LinearContact::Params& contact) {
            const double shear_per_normal =
                contact.shear_stiffness_n_per_m / contact.normal_stiffness_n_per_m;
            if (a.empty()) {
                contact_shear_per_normal = shear_per_normal;
                contact_friction = contact.friction_coefficient;
                peak_stress_in_shear = p.peak_stress_in_shear;
            } else if (std::abs(shear_per_normal / contact_shear_per_normal - 1) > 1e-12 ||
                       contact.friction_coefficient != contact_friction ||
                       p.peak_stress_in_shear != peak_stress_in_shear) {
                throw std::invalid_argument(
                    "ParallelBond::Batch: bonded pairs must share one contact stiffness ratio, "
                    "friction and shear-strength reading");
            }
            const std::size_t k = size();
            if (k % kBlock == 0) data.resize(data.size() + kFields * kStride, 0.0);
            a.push_back(ball_a);
            b.push_back(ball_b);
            ball_count = std::max({ball_count, ball_a + 1, ball_b + 1});
            a3.push_back(3 * static_cast<std::int64_t>(ball_a));
            b3.push_back(3 * static_cast<std::int64_t>(ball_b));
            id.push_back(bond_id);
            failure.push_back(0);
            const double values[kFields] = {p.normal_stiffness_n_per_m,
                                            p.shear_stiffness_n_per_m,
                                            0.25 * p.radius_m * p.radius_m,
                                            p.rest_distance_m,
                                            0.5 * (radius_a - radius_b),
                                            p.inverse_area_per_m2,
                                            p.bending_stress_per_nm,
                                            p.tensile_strength_pa,
                                            p.cohesion_pa,
                                            p.tan_friction,
                                            s.shear_force.x,
                                            s.shear_force.y,
                                            s.shear_force.z,
                                            s.twist_moment_nm,
                                            s.bending_moment.x,
                                            s.bending_moment.y,
                                            s.bending_moment.z,
                                            s.normal.x,
                                            s.normal.y,
                                            s.normal.z,
                                            contact.normal_stiffness_n_per_m,
                                            radius_a + radius_b,
                                            0.0,
                                            0.0,
                                            0.0};
            for (int f = 0; f < kFields; ++f) at(f, k) = values[f];
        }
        LinearContact::Params contact_params(std::size_t i) const {
            const double kn_c = at(kCkn, i);
            return {kn_c, kn_c * contact_shear_per_normal, contact_friction};
        }
        Vec3 contact_shear_force(std::size_t i) const {
            return {at(kCfsx, i), at(kCfsy, i), at(kCfsz, i)};
        }
        double sum_of_radii(std::size_t i) const { return at(kCsum, i); }
        double half_radius_difference(std::size_t i) const { return at(kHalfRadiusDifference, i); }
        // distance_m: the current centre distance (the normal force is k_n A (d - d0))
        State state(std::size_t i, double distance_m) const {
            State s;
            s.normal_force_n = at(kKn, i) * (distance_m - at(kRest, i));
            s.shear_force = {at(kFsx, i), at(kFsy, i), at(kFsz, i)};
            s.twist_moment_nm = at(kMt, i);
            s.bending_moment = {at(kMbx, i), at(kMby, i), at(kMbz, i)};
            s.normal = {at(kNx, i), at(kNy, i), at(kNz, i)};
            return s;
        }
        // The first slot whose failure flag is set (size() if none).
        std::size_t first_failed() const {
            return static_cast<std::size_t>(std::find_if(failure.begin(), failure.end(),
                                                         [](std::uint8_t f) { return f != 0; }) -
                                            failure.begin());
        }
        // Removes the slots whose failure flag is set, keeping the order of the rest.
        void remove_failed() {
            const std::size_t n = size();
            // The slots before the first failed one stay where they are.
            std::size_t w = first_failed();
            for (std::size_t r = w; r < n; ++r) {
                if (failure[r]) continue;
                if (w != r) {
                    a[w] = a[r];
                    b[w] = b[r];
                    id[w] = id[r];
                    a3[w] = a3[r];
                    b3[w] = b3[r];
                    for (int f = 0; f < kFields; ++f) at(f, w) = at(f, r);
                }
                ++w;
            }
            a.resize(w);
            b.resize(w);
            id.resize(w);
            a3.resize(w);
            b3.resize(w);
            failure.assign(w, 0);
            failure_flags_set = false;
            data.resize((w + kBlock - 1) / kBlock * (kFields * kStride));
        }
    };

    // pos, vel, spin, force, torque: interleaved xyz per ball. Adds the forces and
    // torques of the intact bonds and of their pairs' linear contacts to force/torque
    // (block by block, while they are in cache). Returns the number of bonds that failed
    // this step: their slots carry the failure flag, their bond forces are not applied
    // (the linear contact part is), and the engine moves the pair to the contact list.
    // prefetch: while it scatters a block, ask for the next block's fields (the same results
    // bit for bit; faster where the bonds do not stay in the cache between steps).
    static int update_all(Batch& B, const double* pos, const double* vel, const double* spin,
                          double dt, double* force, double* torque, bool prefetch = false);
    // The same step adding into padded sums (dem/padded_sums.hpp) of every ball the batch
    // reaches; where kPaddedSums (AVX2 and AVX-512 builds) only. The same numbers as update_all.
    static int update_all_padded(Batch& B, const double* pos, const double* vel, const double* spin,
                                 double dt, double* force4, double* torque4, bool prefetch = false);

    static double strain_energy(const Params& p, const State& s) {
        return strain_energy(p.normal_stiffness_n_per_m, p.shear_stiffness_n_per_m,
                             p.twist_stiffness_nm_per_rad, p.bending_stiffness_nm_per_rad,
                             s.normal_force_n, s.shear_force, s.twist_moment_nm, s.bending_moment);
    }
    // The same from the stiffnesses k_n A, k_s A, k_s J, k_n I and the forces (for loops over
    // the batch's rows).
    static double strain_energy(double kn, double ks, double kt, double kb, double normal_force_n,
                                const Vec3& shear_force, double twist_moment_nm,
                                const Vec3& bending_moment) {
        return 0.5 * normal_force_n * normal_force_n / kn + 0.5 * norm2(shear_force) / ks +
               0.5 * twist_moment_nm * twist_moment_nm / kt + 0.5 * norm2(bending_moment) / kb;
    }
};

}  // namespace rftdem::dem
