#pragma once
// docs/model.md 2, linear contact: every touching pair without tension capacity
// (unbonded pairs, the compressive part of a bonded pair) and every ball-wall pair.
//   k_n = A E / L,  A = pi min(R_A,R_B)^2,  L = R_A + R_B   (ball-wall: A = pi R^2, L = R)
//   k_s = k_n / k_r,  F_n = k_n U_n (U_n >= 0),  dF_s = -k_s dU_s,  |F_s| <= mu F_n.
// A contact law is a set of static functions (no virtual call in the step loop): it
// builds its parameters, updates its force and reports its stiffness for the time step.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <vector>

#include "dem/vec3.hpp"

namespace rftdem::dem {

struct LinearContact {
    struct Params {
        double normal_stiffness_n_per_m = 0;
        double shear_stiffness_n_per_m = 0;
        double friction_coefficient = 0;
    };
    struct Stiffness {
        double normal_n_per_m, shear_n_per_m;
    };

    static Params ball_ball(double modulus_pa, double stiffness_ratio, double friction, double ra,
                            double rb) {
        const double r = std::min(ra, rb);
        const double kn = std::numbers::pi * r * r * modulus_pa / (ra + rb);
        return {kn, kn / stiffness_ratio, friction};
    }
    static Params ball_wall(double modulus_pa, double stiffness_ratio, double friction, double r) {
        const double kn = std::numbers::pi * r * r * modulus_pa / r;
        return {kn, kn / stiffness_ratio, friction};
    }
    static Stiffness stiffness(const Params& p) {
        return {p.normal_stiffness_n_per_m, p.shear_stiffness_n_per_m};
    }

    // overlap_m > 0; shear_force (already carried into the current contact plane) is
    // incremented by the shear displacement increment and capped by Coulomb.
    // Returns the compressive normal force magnitude. `sliding` reports the cap.
    static double update(const Params& p, double overlap_m, const Vec3& shear_increment_m,
                         Vec3& shear_force, bool& sliding) {
        const double fn = p.normal_stiffness_n_per_m * overlap_m;
        shear_force -= shear_increment_m * p.shear_stiffness_n_per_m;
        const double limit = p.friction_coefficient * fn;
        const double fs2 = norm2(shear_force);
        sliding = fs2 > limit * limit;
        if (sliding) shear_force *= limit / std::sqrt(fs2);
        return fn;
    }

    // The law on precomputed kinematics, shared by the pair kernel and the bond kernel
    // (the compressive linear part of a bonded pair). fs: the shear force carried into
    // the current contact plane; was_touching (1 or 0) zeroes it for a new contact.
    // Returns F_n (0 when apart, and then fs is 0); slide is 1 where the Coulomb cap acts,
    // else 0 (a double, not a bool: a one-byte value would make GCC vectorise the calling
    // loop 32 slots wide, or not at all). Branch-free, for vectorised loops.
    static double apply(double kn, double ks, double mu, double overlap_m, double was_touching,
                        const Vec3& shear_increment_m, Vec3& fs, double& slide) {
        const bool on = overlap_m > 0;
        fs = fs * was_touching;
        fs -= shear_increment_m * ks;
        const double fn = kn * overlap_m;
        const double limit = mu * fn, fs2 = dot(fs, fs);
        const bool capped = on && fs2 > limit * limit;  // docs/model.md 2: |F_s| <= mu F_n
        slide = capped ? 1.0 : 0.0;
        const double scale = capped ? limit / std::sqrt(fs2) : 1.0;
        const double onf = on ? 1.0 : 0.0;
        fs = fs * (scale * onf);
        return fn * onf;
    }

    // ---- The step-loop kernel for ball pairs: structure of arrays, vectorised. ----
    // One slot per pair of the neighbour list (touching or not); non-touching pairs
    // reset their shear force and output nothing.
    struct Batch {
        std::vector<int> a, b;
        std::vector<std::int64_t> a3, b3;  // 64-bit offsets into the xyz arrays
        std::vector<double> sum_radii, half_radius_difference, kn, ks, mu;
        std::vector<double> fsx, fsy, fsz, nx, ny, nz, touching;  // touching: 1 or 0
        std::vector<std::uint8_t> sliding;
        std::size_t size() const { return a.size(); }
        void clear() {
            a.clear();
            b.clear();
            a3.clear();
            b3.clear();
            sliding.clear();
            for_each_array([](std::vector<double>& v) { v.clear(); });
        }
        template <class F>
        void for_each_array(F&& f) {
            for (auto* v : {&sum_radii, &half_radius_difference, &kn, &ks, &mu, &fsx, &fsy, &fsz,
                            &nx, &ny, &nz, &touching})
                f(*v);
        }
        void push(int ball_a, int ball_b, double radius_a, double radius_b, const Params& p) {
            a.push_back(ball_a);
            b.push_back(ball_b);
            a3.push_back(3 * static_cast<std::int64_t>(ball_a));
            b3.push_back(3 * static_cast<std::int64_t>(ball_b));
            sum_radii.push_back(radius_a + radius_b);
            half_radius_difference.push_back(0.5 * (radius_a - radius_b));
            kn.push_back(p.normal_stiffness_n_per_m);
            ks.push_back(p.shear_stiffness_n_per_m);
            mu.push_back(p.friction_coefficient);
            for (auto* v : {&fsx, &fsy, &fsz, &nx, &ny, &nz, &touching}) v->push_back(0.0);
            sliding.push_back(0);
        }
        Params params(std::size_t i) const { return {kn[i], ks[i], mu[i]}; }
        // Appends a pair with its current state (a bond that broke goes on as this contact).
        void push_state(int ball_a, int ball_b, double radius_a, double radius_b, const Params& p,
                        const Vec3& shear_force, const Vec3& normal, double was_touching) {
            push(ball_a, ball_b, radius_a, radius_b, p);
            fsx.back() = shear_force.x;
            fsy.back() = shear_force.y;
            fsz.back() = shear_force.z;
            nx.back() = normal.x;
            ny.back() = normal.y;
            nz.back() = normal.z;
            touching.back() = was_touching;
        }
        // Sorts the slots by (a, b) (pairs appended at breaks come last).
        void sort_by_pair() {
            std::vector<std::size_t> order(size());
            for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
            std::sort(order.begin(), order.end(), [&](std::size_t x, std::size_t y) {
                return a[x] != a[y] ? a[x] < a[y] : b[x] < b[y];
            });
            auto permute = [&](auto& v) {
                auto copy = v;
                for (std::size_t i = 0; i < order.size(); ++i) v[i] = copy[order[i]];
            };
            permute(a);
            permute(b);
            permute(a3);
            permute(b3);
            permute(sliding);
            for_each_array([&](std::vector<double>& v) { permute(v); });
        }
    };

    // Adds the forces and torques of the touching pairs to force/torque (interleaved xyz).
    static void update_all(Batch& B, const double* pos, const double* vel, const double* spin,
                           double dt, double* force, double* torque);
    // The same, adding into padded sums (dem/padded_sums.hpp: four doubles a ball).
    static void update_all_padded(Batch& B, const double* pos, const double* vel,
                                  const double* spin, double dt, double* force4, double* torque4);

    // Elastic energy stored in the contact (J); the slip part is dissipated.
    static double strain_energy(const Params& p, double overlap_m, const Vec3& shear_force) {
        return 0.5 * p.normal_stiffness_n_per_m * overlap_m * overlap_m +
               0.5 * norm2(shear_force) / p.shear_stiffness_n_per_m;
    }
};

}  // namespace rftdem::dem
