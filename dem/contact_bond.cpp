// The linear contact bond's batch: the intact bonds as slots of flat arrays, one pass per step
// (kinematics, the law's reference update, failure, forces), then the scatter.
#include "dem/contact_bond.hpp"

#include <cmath>
#include <numbers>
#include <stdexcept>
#include <vector>

namespace rftdem::dem {

ContactBond::Params ContactBond::make(double ra, double rb, double rest_distance_m,
                                      double modulus_pa, double stiffness_ratio,
                                      double radius_multiplier, double tensile_strength_pa,
                                      double cohesion_pa, double friction_angle_rad) {
    Params p{};
    p.radius_m = radius_multiplier * std::min(ra, rb);
    p.area_m2 = std::numbers::pi * p.radius_m * p.radius_m;
    p.normal_stiffness_n_per_m = modulus_pa / (ra + rb) * p.area_m2;
    p.shear_stiffness_n_per_m = p.normal_stiffness_n_per_m / stiffness_ratio;
    p.rest_distance_m = rest_distance_m;
    p.normal_strength_n = tensile_strength_pa * p.area_m2;
    p.shear_strength_n = cohesion_pa * p.area_m2;
    p.tan_friction = std::tan(friction_angle_rad);
    return p;
}

namespace {

class ContactBondLaw final : public BondLaw {
  public:
    void add(int id, int a, int b, double ra, double rb, double rest_distance_m, const Vec3& normal,
             const BondSpec& s, const LinearContact::Params& contact) override {
        a_.push_back(a);
        b_.push_back(b);
        id_.push_back(id);
        half_radius_difference_.push_back(0.5 * (ra - rb));
        params_.push_back(ContactBond::make(
            ra, rb, rest_distance_m, s.modulus_pa, s.stiffness_ratio, s.radius_multiplier,
            s.tensile_strength_pa, s.cohesion_pa, s.friction_angle_rad));
        State st;
        st.normal = normal;
        state_.push_back(st);
        contact_.push_back(contact);
        failure_.push_back(0);
        if (constants_.size() <= static_cast<std::size_t>(id)) constants_.resize(id + 1);
        const ContactBond::Params& p = params_.back();
        constants_[id] = {p.normal_stiffness_n_per_m,
                          p.shear_stiffness_n_per_m,
                          0,
                          0,
                          p.rest_distance_m,
                          p.radius_m,
                          p.area_m2,
                          p.normal_strength_n / p.area_m2,
                          p.shear_strength_n / p.area_m2,
                          p.tan_friction};
    }
    std::size_t size() const override { return a_.size(); }
    const int* balls_a() const override { return a_.data(); }
    const int* balls_b() const override { return b_.data(); }
    const int* ids() const override { return id_.data(); }

    int update_all(const double* pos, const double* vel, const double* spin, double dt,
                   double* force, double* torque) override {
        int failures = 0;
        for (std::size_t k = 0; k < a_.size(); ++k) {
            const std::size_t a3 = 3 * static_cast<std::size_t>(a_[k]),
                              b3 = 3 * static_cast<std::size_t>(b_[k]);
            const Vec3 d{pos[b3] - pos[a3], pos[b3 + 1] - pos[a3 + 1], pos[b3 + 2] - pos[a3 + 2]};
            const double dist = norm(d);
            const Vec3 n = d * (1.0 / dist);
            // the contact point in the middle of the gap: arms la n from A and -lb n from B
            const double la = 0.5 * dist + half_radius_difference_[k],
                         lb = 0.5 * dist - half_radius_difference_[k];
            const Vec3 wa{spin[a3], spin[a3 + 1], spin[a3 + 2]},
                wb{spin[b3], spin[b3 + 1], spin[b3 + 2]};
            const Vec3 va{vel[a3], vel[a3 + 1], vel[a3 + 2]}, vb{vel[b3], vel[b3 + 1], vel[b3 + 2]};
            const Vec3 vrel = vb - va - cross(wb * lb + wa * la, n);
            State& s = state_[k];
            ContactBond::update(params_[k], s, n, dist, (vrel - n * dot(vrel, n)) * dt,
                                0.5 * dot(wa + wb, n) * dt);
            failure_[k] = static_cast<std::uint8_t>(ContactBond::failure(params_[k], s));
            if (failure_[k]) {  // a failed bond applies no force
                ++failures;
                continue;
            }
            const Vec3 fb = s.shear_force - n * s.normal_force_n;  // on B
            const Vec3 n_cross_t = cross(n, s.shear_force);
            const Vec3 tb = -n_cross_t * lb, ta = -n_cross_t * la;
            for (int c = 0; c < 3; ++c) {
                force[b3 + c] += (&fb.x)[c];
                force[a3 + c] -= (&fb.x)[c];
                torque[b3 + c] += (&tb.x)[c];
                torque[a3 + c] += (&ta.x)[c];
            }
        }
        return failures;
    }
    const std::uint8_t* failures() const override { return failure_.data(); }
    void remove_failed() override {
        std::size_t w = 0;
        for (std::size_t r = 0; r < a_.size(); ++r) {
            if (failure_[r]) continue;
            a_[w] = a_[r];
            b_[w] = b_[r];
            id_[w] = id_[r];
            half_radius_difference_[w] = half_radius_difference_[r];
            params_[w] = params_[r];
            state_[w] = state_[r];
            contact_[w] = contact_[r];
            ++w;
        }
        for (auto* v : {&a_, &b_, &id_}) v->resize(w);
        half_radius_difference_.resize(w);
        params_.resize(w);
        state_.resize(w);
        contact_.resize(w);
        failure_.assign(w, 0);
    }

    BondState state(std::size_t slot, double distance_m) const override {
        State s = state_[slot];
        s.normal_force_n =
            params_[slot].normal_stiffness_n_per_m * (distance_m - params_[slot].rest_distance_m);
        return s;
    }
    BondConstants constants(int id) const override { return constants_.at(id); }
    double add_strain_energy(const std::vector<Vec3>& position, double sum) const override {
        for (std::size_t k = 0; k < a_.size(); ++k)
            sum += ContactBond::strain_energy(params_[k],
                                              state(k, norm(position[b_[k]] - position[a_[k]])));
        return sum;
    }
    void add_stiffness(const std::vector<Vec3>&, const std::vector<double>& radius,
                       std::vector<double>& kt, std::vector<double>& kr) const override {
        for (std::size_t k = 0; k < a_.size(); ++k)
            for (int i : {a_[k], b_[k]}) {
                kt[i] += params_[k].normal_stiffness_n_per_m + params_[k].shear_stiffness_n_per_m;
                // the shear spring at the contact point (arm ~ R) resists rotation
                kr[i] += params_[k].shear_stiffness_n_per_m * radius[i] * radius[i];
            }
    }
    LinearContact::Params contact_params(std::size_t slot) const override { return contact_[slot]; }
    Vec3 contact_shear_force(std::size_t slot) const override { return state_[slot].shear_force; }
    double half_radius_difference(std::size_t slot) const override {
        return half_radius_difference_[slot];
    }

  private:
    using State = ContactBond::State;
    std::vector<int> a_, b_, id_;
    std::vector<double> half_radius_difference_;
    std::vector<ContactBond::Params> params_;
    std::vector<State> state_;
    std::vector<LinearContact::Params> contact_;
    std::vector<std::uint8_t> failure_;
    std::vector<BondConstants> constants_;  // by bond id
};

}  // namespace

std::unique_ptr<BondLaw> make_contact_bond_law(const LawSettings&) {
    return std::make_unique<ContactBondLaw>();
}

const std::vector<LawSetting>& contact_bond_settings() {
    static const std::vector<LawSetting> none;
    return none;
}

}  // namespace rftdem::dem
