#include "dem/scene.hpp"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <string>

#include "dem/instability.hpp"

namespace rftdem::dem {

namespace {
using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0) {
    return std::chrono::duration<double>(Clock::now() - t0).count();
}

// docs/model.md 3: local non-viscous damping, each component reduced by beta |F_i| sign(v_i).
std::string format_seconds(double s) {
    char b[32];
    std::snprintf(b, sizeof b, "%.4g s", s);
    return b;
}

inline double sign(double v) { return (v > 0 ? 1.0 : 0.0) - (v < 0 ? 1.0 : 0.0); }
inline double damped(double f, double v, double beta) { return f - beta * std::abs(f) * sign(v); }
}  // namespace

Scene::Scene(const ContactSettings& settings) : settings_(settings) {
    if (!(settings.ball_modulus_pa > 0) || !(settings.ball_stiffness_ratio > 0) ||
        settings.friction_coefficient < 0 || settings.local_damping < 0 ||
        settings.local_damping >= 1)
        throw std::invalid_argument(
            "ContactSettings: modulus and stiffness ratio must be > 0, friction >= 0, damping in "
            "[0,1)");
}

int Scene::add_ball(const Vec3& p, double radius_m, double density_kg_m3) {
    if (!(radius_m > 0) || !(density_kg_m3 > 0))
        throw std::invalid_argument("add_ball: radius and density must be > 0");
    position.push_back(p);
    velocity.push_back({});
    spin.push_back({});
    force.push_back({});
    torque.push_back({});
    external_force_.push_back({});
    radius.push_back(radius_m);
    const double m = density_kg_m3 * 4.0 / 3.0 * std::numbers::pi * radius_m * radius_m * radius_m;
    mass.push_back(m);
    inertia.push_back(0.4 * m * radius_m * radius_m);
    flags.push_back(0);
    prepared_ = false;
    return static_cast<int>(position.size()) - 1;
}

void Scene::set_external_force(int ball, const Vec3& force_n) {
    external_force_.at(ball) = force_n;
    // from now on the padded sums restart from the external forces, as they are (a -0 stays -0)
    any_external_force_ = true;
    sums_restarted_ = false;  // the padded sums started from the old value
}

void Scene::set_bond_law_settings(const LawSettings& settings) {
    if (!bond_a_.empty())
        throw std::logic_error("set_bond_law_settings: the scene has bonds already");
    law_settings_ = settings;
}

void Scene::set_bond_prefetch(BondPrefetch mode) {
    bond_prefetch_ = mode;
    for (const auto& law : laws_)
        if (law) law->set_prefetch(mode);
}

void Scene::set_padded_sums(bool on) {
    padded_sums_ = on;
    sums_restarted_ = false;
    for (const auto& law : laws_)
        if (law) law->set_padded_sums(on);
}

int Scene::add_bond(int a, int b, const BondSpec& s) {
    const int n = static_cast<int>(position.size());
    if (a < 0 || b < 0 || a >= n || b >= n || a == b)
        throw std::invalid_argument("add_bond: bad ball index");
    if (!(s.modulus_pa > 0) || !(s.stiffness_ratio > 0) || !(s.radius_multiplier > 0) ||
        s.moment_factor < 0 || s.tensile_strength_pa < 0 || s.cohesion_pa < 0 ||
        !(s.friction_angle_rad >= 0 && s.friction_angle_rad < 0.5 * std::numbers::pi))
        throw std::invalid_argument("add_bond: bond property out of range (bond " +
                                    std::to_string(bond_a_.size()) + ")");
    if (s.law < 0 || s.law >= static_cast<int>(bond_laws().size()))
        throw std::invalid_argument("add_bond: no bond law " + std::to_string(s.law));
    const Vec3 d = position[b] - position[a];
    const double dist = norm(d);
    const int id = static_cast<int>(bond_a_.size());
    if (laws_.size() < bond_laws().size()) laws_.resize(bond_laws().size());
    auto& law = laws_[static_cast<std::size_t>(s.law)];
    if (!law) {
        law = bond_laws()[static_cast<std::size_t>(s.law)].make(law_settings_);
        law->set_prefetch(bond_prefetch_);
        law->set_padded_sums(padded_sums_);
    }
    bond_a_.push_back(a);
    bond_b_.push_back(b);
    law_of_.push_back(s.law);
    BondState st;
    st.normal = d * (1.0 / dist);
    broken_state_.push_back(st);
    slot_of_.push_back(static_cast<int>(law->size()));
    law->add(id, a, b, radius[a], radius[b], dist, st.normal, s,
             LinearContact::ball_ball(settings_.ball_modulus_pa, settings_.ball_stiffness_ratio,
                                      settings_.friction_coefficient, radius[a], radius[b]));
    return id;
}

std::size_t Scene::intact_bond_count() const {
    std::size_t n = 0;
    for (const auto& law : laws_)
        if (law) n += law->size();
    return n;
}

int Scene::add_wall(const Vec3& point, const Vec3& normal, const Vec3& vel) {
    Wall w;
    w.point = point;
    w.normal = normal * (1.0 / norm(normal));
    w.velocity = vel;
    walls.push_back(w);
    prepared_ = false;
    return static_cast<int>(walls.size()) - 1;
}

void Scene::prepare() {
    const std::size_t n = position.size();
    if (n == 0) throw std::invalid_argument("Scene: no balls");
    min_radius_ = *std::min_element(radius.begin(), radius.end());
    if (skin_m <= 0) skin_m = 0.1 * min_radius_;
    acceleration_.assign(n, {});
    angular_acceleration_.assign(n, {});
    wall_params_.resize(n);
    for (std::size_t i = 0; i < n; ++i)
        wall_params_[i] =
            LinearContact::ball_wall(settings_.ball_modulus_pa, settings_.ball_stiffness_ratio,
                                     settings_.friction_coefficient, radius[i]);
    wall_shear_.assign(walls.size(), std::vector<Vec3>(n));
    wall_sliding_.assign(walls.size(), std::vector<std::uint8_t>(n, 0));
    wall_candidates_.assign(walls.size(), {});
    breaks.reserve(bond_a_.size());  // at most one event per bond: no allocation when they break
    flags_seen_.clear();
    refresh_ball_factors();
    prepared_ = true;
    rebuild_neighbours();
    // Forces at the initial state (no increment), so the first half kick is consistent.
    compute_forces(0.0);
    if (sums_padded_) {
        take_padded_sums(0, n);
        sums_restarted_ = true;
    }
    for (std::size_t q = 0; q < 3 * n; ++q) {
        (&acceleration_[0].x)[q] = (&force[0].x)[q] * inverse_mass_[q];
        (&angular_acceleration_[0].x)[q] = (&torque[0].x)[q] * inverse_inertia_[q];
    }
}

void Scene::rebuild_neighbours() {
    const auto t0 = Clock::now();
    const std::size_t n = position.size();
    const double rmax = *std::max_element(radius.begin(), radius.end());
    const double cell = 2.0 * rmax + skin_m;
    Vec3 lo = position[0], hi = position[0];
    for (const Vec3& p : position) {
        lo = {std::min(lo.x, p.x), std::min(lo.y, p.y), std::min(lo.z, p.z)};
        hi = {std::max(hi.x, p.x), std::max(hi.y, p.y), std::max(hi.z, p.z)};
    }
    auto cells_along = [&](double span) {
        return std::max(1, std::min(1024, static_cast<int>(span / cell) + 1));
    };
    const int nx = cells_along(hi.x - lo.x), ny = cells_along(hi.y - lo.y),
              nz = cells_along(hi.z - lo.z);
    auto cell_of = [&](double v, double l, int m) {
        return std::min(m - 1, std::max(0, static_cast<int>((v - l) / cell)));
    };
    cell_head_.assign(static_cast<std::size_t>(nx) * ny * nz, -1);
    cell_next_.assign(n, -1);
    // Inserted in increasing index order, so each cell lists its balls in decreasing order: the
    // walk below stops at the first j <= i and visits only the pairs it keeps.
    for (int i = 0; i < static_cast<int>(n); ++i) {
        const Vec3& p = position[i];
        const std::size_t c =
            (static_cast<std::size_t>(cell_of(p.z, lo.z, nz)) * ny + cell_of(p.y, lo.y, ny)) * nx +
            cell_of(p.x, lo.x, nx);
        cell_next_[i] = cell_head_[c];
        cell_head_[c] = i;
    }
    // Intact bonded pairs carry their linear contact in the bond kernel: leave them out.
    bond_partner_start_.assign(n + 1, 0);
    for (const auto& law : laws_)
        if (law) {
            const int *la = law->balls_a(), *lb = law->balls_b();
            for (std::size_t k = 0; k < law->size(); ++k)
                ++bond_partner_start_[std::min(la[k], lb[k]) + 1];
        }
    for (std::size_t i = 0; i < n; ++i) bond_partner_start_[i + 1] += bond_partner_start_[i];
    bond_partner_.resize(static_cast<std::size_t>(bond_partner_start_[n]));
    {
        std::vector<int>& fill = partners_scratch_;
        fill.assign(bond_partner_start_.begin(), bond_partner_start_.end() - 1);
        for (const auto& law : laws_)
            if (law) {
                const int *la = law->balls_a(), *lb = law->balls_b();
                for (std::size_t k = 0; k < law->size(); ++k)
                    bond_partner_[fill[std::min(la[k], lb[k])]++] = std::max(la[k], lb[k]);
            }
    }
    auto bonded = [&](int i, int j) {  // i < j; listed under the smaller index
        for (int q = bond_partner_start_[i]; q < bond_partner_start_[i + 1]; ++q)
            if (bond_partner_[q] == j) return true;
        return false;
    };
    if (pairs_unsorted_) {
        pairs_.sort_by_pair();
        pairs_unsorted_ = false;
    }
    pairs_scratch_.clear();
    std::vector<int>& partners = partners_scratch_;
    for (int i = 0; i < static_cast<int>(n); ++i) {
        const Vec3& p = position[i];
        const int cx = cell_of(p.x, lo.x, nx), cy = cell_of(p.y, lo.y, ny),
                  cz = cell_of(p.z, lo.z, nz);
        partners.clear();
        for (int z = std::max(0, cz - 1); z <= std::min(nz - 1, cz + 1); ++z)
            for (int y = std::max(0, cy - 1); y <= std::min(ny - 1, cy + 1); ++y)
                for (int x = std::max(0, cx - 1); x <= std::min(nx - 1, cx + 1); ++x)
                    for (int j = cell_head_[(static_cast<std::size_t>(z) * ny + y) * nx + x];
                         j >= 0; j = cell_next_[j]) {
                        if (j <= i) break;
                        const double reach = radius[i] + radius[j] + skin_m;
                        if (norm2(position[j] - p) < reach * reach && !bonded(i, j))
                            partners.push_back(j);
                    }
        std::sort(partners.begin(), partners.end());
        for (int j : partners)
            pairs_scratch_.push(
                i, j, radius[i], radius[j],
                LinearContact::ball_ball(settings_.ball_modulus_pa, settings_.ball_stiffness_ratio,
                                         settings_.friction_coefficient, radius[i], radius[j]));
    }
    // Carry the shear state of pairs that stay in the list (both lists sorted by (a,b)).
    std::size_t k = 0;
    const std::size_t old_n = pairs_.size();
    for (std::size_t s = 0; s < pairs_scratch_.size(); ++s) {
        const int a = pairs_scratch_.a[s], b = pairs_scratch_.b[s];
        while (k < old_n && (pairs_.a[k] < a || (pairs_.a[k] == a && pairs_.b[k] < b))) ++k;
        if (k < old_n && pairs_.a[k] == a && pairs_.b[k] == b) {
            pairs_scratch_.fsx[s] = pairs_.fsx[k];
            pairs_scratch_.fsy[s] = pairs_.fsy[k];
            pairs_scratch_.fsz[s] = pairs_.fsz[k];
            pairs_scratch_.nx[s] = pairs_.nx[k];
            pairs_scratch_.ny[s] = pairs_.ny[k];
            pairs_scratch_.nz[s] = pairs_.nz[k];
            pairs_scratch_.touching[s] = pairs_.touching[k];
            pairs_scratch_.sliding[s] = pairs_.sliding[k];
        }
    }
    std::swap(pairs_, pairs_scratch_);
    for (std::size_t w = 0; w < walls.size(); ++w) {
        auto& cand = wall_candidates_[w];
        cand.clear();
        for (int i = 0; i < static_cast<int>(n); ++i) {
            const double h = dot(position[i] - walls[w].point, walls[w].normal);
            if (h < radius[i] + skin_m)
                cand.push_back(i);
            else
                wall_shear_[w][i] = {};
        }
    }
    reference_position_ = position;
    wall_reference_point_.resize(walls.size());
    for (std::size_t w = 0; w < walls.size(); ++w) wall_reference_point_[w] = walls[w].point;
    ++rebuilds_;
    if (profiling_) profile_.search += seconds_since(t0);
    refresh_time_step();
}

double Scene::critical_time_step() const {
    // docs/model.md 3: K from the actual stiffnesses of what acts on each ball now: intact
    // bonds (their own per-bond E), touching ball pairs and touching walls. Refreshed at
    // every neighbour rebuild and every kTimeStepRefreshSteps steps, so new contacts are
    // counted; the margin between safety * sqrt(m/K) and the velocity Verlet limit
    // (>= sqrt(2) sqrt(m/K) by Gershgorin's bound) covers the contacts that form between.
    const std::size_t n = position.size();
    std::vector<double>& kt = stiffness_scratch_t_;  // reused: no allocation in the step loop
    std::vector<double>& kr = stiffness_scratch_r_;
    kt.assign(n, 0.0);
    kr.assign(n, 0.0);
    for (const auto& law : laws_)
        if (law) law->add_stiffness(position, radius, kt, kr);
    for (std::size_t c = 0; c < pairs_.size(); ++c) {
        const int a = pairs_.a[c], b = pairs_.b[c];
        const double sum = radius[a] + radius[b];
        if (norm2(position[b] - position[a]) >= sum * sum) continue;
        const auto s = LinearContact::stiffness(pairs_.params(c));
        for (int i : {a, b}) {
            kt[i] += s.normal_n_per_m + s.shear_n_per_m;
            kr[i] += s.shear_n_per_m * radius[i] * radius[i];
        }
    }
    for (std::size_t w = 0; w < walls.size(); ++w)
        for (int i : wall_candidates_[w]) {
            if (dot(position[i] - walls[w].point, walls[w].normal) >= radius[i]) continue;
            const auto s = LinearContact::stiffness(wall_params_[i]);
            kt[i] += s.normal_n_per_m + s.shear_n_per_m;
            kr[i] += s.shear_n_per_m * radius[i] * radius[i];
        }
    double dt = std::numeric_limits<double>::infinity();
    for (std::size_t i = 0; i < n; ++i) {
        if (kt[i] > 0) dt = std::min(dt, std::sqrt(mass[i] / kt[i]));
        if (kr[i] > 0) dt = std::min(dt, std::sqrt(inertia[i] / kr[i]));
    }
    if (!std::isfinite(dt)) {  // nothing touches: use a lone ball on a wall as the scale
        for (std::size_t i = 0; i < n; ++i) {
            const auto s = LinearContact::stiffness(wall_params_[i]);
            dt = std::min(dt, std::sqrt(mass[i] / (s.normal_n_per_m + s.shear_n_per_m)));
        }
    }
    return dt;
}

void Scene::refresh_time_step() {
    dt_ = fixed_dt_ > 0 ? fixed_dt_ : safety_ * critical_time_step();
}

void Scene::compute_forces(double dt) {
    const std::size_t n = position.size();
    auto t0 = Clock::now();
    // Bonds (docs/model.md 2): each law's batched kernel, which also adds the forces, into
    // padded sums where every law has them (the contacts and walls then add into them too, and
    // the step's last loop takes them), or into the balls' arrays. The same additions in the
    // same order either way: the external force, then the laws', the contacts', the walls'.
    bool any_law = false, all_padded = true;
    for (const auto& law : laws_)
        if (law) {
            any_law = true;
            all_padded = all_padded && law->adds_padded();
        }
    const bool padded = any_law && all_padded;
    if (padded) {
        if (!sums_restarted_ || force4_.size() != 4 * n) {
            force4_.resize(4 * n);
            torque4_.resize(4 * n);
            pad_xyz(&external_force_[0].x, force4_.data(), static_cast<std::int64_t>(n));
            std::fill(torque4_.begin(), torque4_.end(), 0.0);
        }
    } else {
        for (std::size_t i = 0; i < n; ++i) {
            force[i] = external_force_[i];
            torque[i] = {};
        }
    }
    sums_padded_ = padded;
    sums_restarted_ = false;
    double* const fsum = padded ? force4_.data() : &force[0].x;
    double* const tsum = padded ? torque4_.data() : &torque[0].x;
    const std::size_t record = padded ? 4 : 3;  // doubles a ball in fsum and tsum
    const double* pos = &position[0].x;
    const double* vel = &velocity[0].x;
    const double* spn = &spin[0].x;
    for (const auto& law : laws_) {
        if (!law) continue;
        const int failed = padded ? law->update_all_padded(pos, vel, spn, dt, fsum, tsum)
                                  : law->update_all(pos, vel, spn, dt, fsum, tsum);
        if (failed == 0) continue;
        // docs/model.md 2: removed at once, the pair continues as a linear contact
        const std::uint8_t* failure = law->failures();
        const int *ids = law->ids(), *balls_a = law->balls_a(), *balls_b = law->balls_b();
        const std::size_t slots = law->size();
        std::size_t first_failed = slots;
        for (std::size_t k = 0; k < slots; ++k) {
            if (!failure[k]) continue;
            first_failed = std::min(first_failed, k);
            const int id = ids[k], a = balls_a[k], b = balls_b[k];
            const double dist = norm(position[b] - position[a]);
            const BondState st = law->state(k, dist);
            const Vec3 contact_point =
                position[a] + st.normal * (0.5 * dist + law->half_radius_difference(k));
            breaks.push_back({step_, time_, contact_point, failure[k] == 1, id});
            broken_state_[id] = st;
            slot_of_[id] = -1;
            const double touching =
                radius[a] + radius[b] > dist ? 1.0 : 0.0;  // as the kernel saw it this step
            pending_pairs_.push_back(
                {a, b, law->contact_params(k), law->contact_shear_force(k), st.normal, touching});
        }
        law->remove_failed();  // the arrays change: ask again; the slots before the first
        const int* slot_ids = law->ids();  // failed one keep their place
        for (std::size_t k = first_failed, kept = law->size(); k < kept; ++k)
            slot_of_[slot_ids[k]] = static_cast<int>(k);
    }
    if (profiling_) {
        const auto t1 = Clock::now();
        profile_.bonds += std::chrono::duration<double>(t1 - t0).count();
        t0 = t1;
    }
    // Linear contacts between balls (compression only).
    if (padded)
        LinearContact::update_all_padded(pairs_, pos, vel, spn, dt, fsum, tsum);
    else
        LinearContact::update_all(pairs_, pos, vel, spn, dt, fsum, tsum);
    // docs/model.md 2: the pair of a broken bond continues as a linear contact, from the next
    // step on (this step its contact force came from the bond kernel), with its state.
    for (const PendingPair& q : pending_pairs_) {
        pairs_.push_state(q.a, q.b, radius[q.a], radius[q.b], q.params, q.shear_force, q.normal,
                          q.touching);
        pairs_unsorted_ = true;
    }
    pending_pairs_.clear();
    if (profiling_) {
        const auto t1 = Clock::now();
        profile_.contacts += std::chrono::duration<double>(t1 - t0).count();
        t0 = t1;
    }
    // Ball-wall contacts (L = R, A = pi R^2).
    for (std::size_t w = 0; w < walls.size(); ++w) {
        Wall& wall = walls[w];
        wall.force_on_wall = {};
        const Vec3 nw = wall.normal;
        for (int i : wall_candidates_[w]) {
            const double overlap = radius[i] - dot(position[i] - wall.point, nw);
            Vec3& fs = wall_shear_[w][i];
            if (overlap <= 0) {
                fs = {};
                continue;
            }
            const Vec3 arm = nw * (-(radius[i] - 0.5 * overlap));
            const Vec3 vrel = velocity[i] + cross(spin[i], arm) - wall.velocity;
            const Vec3 vs = vrel - nw * dot(vrel, nw);
            bool sliding;
            const double fn = LinearContact::update(wall_params_[i], overlap, vs * dt, fs, sliding);
            wall_sliding_[w][i] = sliding;
            const Vec3 f = nw * fn + fs;
            const Vec3 t = cross(arm, fs);
            double* const fi = fsum + record * static_cast<std::size_t>(i);
            double* const ti = tsum + record * static_cast<std::size_t>(i);
            fi[0] += f.x;
            fi[1] += f.y;
            fi[2] += f.z;
            ti[0] += t.x;
            ti[1] += t.y;
            ti[2] += t.z;
            wall.force_on_wall -= f;
        }
    }
    if (profiling_) profile_.walls += seconds_since(t0);
}

void Scene::refresh_ball_factors() {
    // Per component (3 per ball), so the integration loops run over flat arrays. The
    // inverse masses carry the prescribed-motion flags (0 for a fixed component), and so
    // do the stored accelerations: a fixed component is never kicked.
    const std::size_t n = position.size();
    const bool have_state = acceleration_.size() == n && flags_seen_.size() == n;
    inverse_mass_.resize(3 * n);
    inverse_inertia_.resize(3 * n);
    mass3_.resize(3 * n);
    inertia3_.resize(3 * n);
    const double beta = settings_.local_damping;
    any_fixed_ = false;
    for (std::size_t i = 0; i < n; ++i) {
        const bool free_t = !(flags[i] & kFixTranslation), free_r = !(flags[i] & kFixRotation);
        any_fixed_ = any_fixed_ || !free_t || !free_r;
        for (std::size_t c = 0; c < 3; ++c) {
            inverse_mass_[3 * i + c] = free_t ? 1.0 / mass[i] : 0.0;
            inverse_inertia_[3 * i + c] = free_r ? 1.0 / inertia[i] : 0.0;
            mass3_[3 * i + c] = mass[i];
            inertia3_[3 * i + c] = inertia[i];
        }
        if (!have_state) continue;
        // A component released from prescribed motion starts with the damped acceleration
        // of the last forces (its velocity has not changed since they were computed); a
        // component that becomes fixed has none.
        double* acc = &acceleration_[i].x;
        double* aacc = &angular_acceleration_[i].x;
        const bool was_free_t = !(flags_seen_[i] & kFixTranslation),
                   was_free_r = !(flags_seen_[i] & kFixRotation);
        for (std::size_t c = 0; c < 3; ++c) {
            if (free_t != was_free_t)
                acc[c] =
                    free_t ? damped((&force[i].x)[c], (&velocity[i].x)[c], beta) / mass[i] : 0.0;
            if (free_r != was_free_r)
                aacc[c] =
                    free_r ? damped((&torque[i].x)[c], (&spin[i].x)[c], beta) / inertia[i] : 0.0;
        }
    }
    flags_seen_ = flags;
}

void Scene::take_padded_sums(std::size_t first, std::size_t count) {
    const auto balls = static_cast<std::int64_t>(count);
    unpad_xyz_restart(force4_.data() + 4 * first, &force[first].x,
                      any_external_force_ ? &external_force_[first].x : nullptr, balls);
    unpad_xyz_restart(torque4_.data() + 4 * first, &torque[first].x, nullptr, balls);
}

// Damped forces at t+dt with the sign of v(t+dt/2) (docs/model.md 3); second half kick;
// kinetic energy; the damping's activity and, when tracked, its exact loss. The exact loss is a
// third reduction in the step's last loop, which costs about a tenth of a crush's time at
// 1.8 mm: only the energy tests ask for it.
template <bool kExactLoss, bool kAnyFixed>
void Scene::finish_step() {
    const double dt = dt_, half = 0.5 * dt;
    const double beta = settings_.local_damping;
    double* __restrict v = &velocity[0].x;
    double* __restrict w = &spin[0].x;
    const double* __restrict im = inverse_mass_.data();
    const double* __restrict ii = inverse_inertia_.data();
    double* __restrict acc_out = &acceleration_[0].x;
    double* __restrict aacc_out = &angular_acceleration_[0].x;
    const double* __restrict mq = mass3_.data();
    const double* __restrict iq = inertia3_.data();
    double twice_ke = 0, damping_power = 0, damping_bound = 0;
    // Padded sums are taken a chunk of balls at a time, just before the loop reads them.
    const std::size_t n = position.size(), chunk = sums_padded_ ? kFinishChunk : n;
    for (std::size_t first = 0; first < n; first += chunk) {
        const std::size_t count = std::min(chunk, n - first);
        if (sums_padded_) take_padded_sums(first, count);
        {  // a block of its own: f and m are read only within it
            const double* __restrict f = &force[0].x;
            const double* __restrict m = &torque[0].x;
#pragma omp simd reduction(+ : twice_ke, damping_power, damping_bound)
            for (std::size_t q = 3 * first; q < 3 * (first + count); ++q) {
                const double a = damped(f[q], v[q], beta) * im[q];
                const double b = damped(m[q], w[q], beta) * ii[q];
                acc_out[q] = a;
                aacc_out[q] = b;
                const double vq = v[q] + a * half;
                const double wq = w[q] + b * half;
                // The damping force beta |F| sign(v(t+dt/2)) acts over the kicks on either side of
                // t+dt, while the ball moves by about v(t+dt) dt: its loss is that product
                // (negative in the rare step where the velocity changes sign between the two). A
                // fixed component (inverse mass 0) is not damped: its motion is prescribed. (A
                // crush fixes no ball: the plates are walls; the test is left out then.)
                const bool free_t = !kAnyFixed || im[q] > 0, free_r = !kAnyFixed || ii[q] > 0;
                if constexpr (kExactLoss)
                    damping_power += (free_t ? std::abs(f[q]) * sign(v[q]) * vq : 0.0) +
                                     (free_r ? std::abs(m[q]) * sign(w[q]) * wq : 0.0);
                damping_bound +=
                    (free_t ? std::abs(f[q] * v[q]) : 0.0) + (free_r ? std::abs(m[q] * w[q]) : 0.0);
                v[q] = vq;
                w[q] = wq;
                twice_ke += mq[q] * vq * vq + iq[q] * wq * wq;
            }
        }
    }
    if (sums_padded_) sums_restarted_ = true;
    kinetic_energy_ = 0.5 * twice_ke;
    if constexpr (kExactLoss) damping_dissipation_ += beta * damping_power * dt;
    damping_activity_ += beta * damping_bound * dt;
}

void Scene::step() {
    if (!prepared_) prepare();
    auto t0 = Clock::now();
    const std::size_t n = position.size(), n3 = 3 * n;
    const double dt = dt_, half = 0.5 * dt;
    // Prescribed motion lives in the inverse masses (0 where fixed): the loops are branch-free.
    if (flags != flags_seen_) refresh_ball_factors();
    double* __restrict x = &position[0].x;
    double* __restrict v = &velocity[0].x;
    double* __restrict w = &spin[0].x;
    const double* __restrict acc = &acceleration_[0].x;
    const double* __restrict aacc = &angular_acceleration_[0].x;
    // docs/model.md 3: an unstable run stops loudly. Even a violent but stable event (a
    // ball squeezed out of a collapsing particle at ~100 m/s) moves a ball < 5 % of its
    // radius per step; an unstable mode grows by a large factor per step and passes
    // 25 % within a step or two. NaN fails the comparisons too (counted, not maxed: a
    // max would skip it). The energy budget in crush() catches what stays slower.
    const double step_limit = 0.25 * min_radius_, step_limit2 = step_limit * step_limit / (dt * dt);
    const double half_skin2 = 0.25 * skin_m * skin_m;
    // Each ball's |v|^2 is at most the sum over all balls, and its move's square at most 3 times
    // its largest component's: while that sum stays below the speed limit and 3 times the
    // largest component's square below the half skin's, with a margin for the rounding of the
    // sums, no ball can pass either limit. The ball-by-ball sums below are computed only when
    // one may: the same decisions (a NaN velocity makes the sum NaN, which fails the test).
    const double margin = 1.0 / 1.0001;
    const double* __restrict ref = &reference_position_[0].x;
    double speed2_sum = 0, max_component_move2 = 0;
    // Velocity Verlet: half kick with a(t), drift.
#pragma omp simd reduction(+ : speed2_sum) reduction(max : max_component_move2)
    for (std::size_t q = 0; q < n3; ++q) {
        v[q] += acc[q] * half;  // fixed components have zero acceleration
        w[q] += aacc[q] * half;
        x[q] += v[q] * dt;
        const double d = x[q] - ref[q], d2 = d * d;
        speed2_sum += v[q] * v[q];
        max_component_move2 = d2 > max_component_move2 ? d2 : max_component_move2;
    }
    int too_fast = 0;
    double max_move2 = 0;
    if (!(speed2_sum <= margin * step_limit2 && 3 * max_component_move2 <= margin * half_skin2)) {
#pragma omp simd reduction(+ : too_fast) reduction(max : max_move2)
        for (std::size_t i = 0; i < n; ++i) {
            const double v2 =
                v[3 * i] * v[3 * i] + v[3 * i + 1] * v[3 * i + 1] + v[3 * i + 2] * v[3 * i + 2];
            too_fast += v2 <= step_limit2 ? 0 : 1;
            const double dx = x[3 * i] - ref[3 * i], dy = x[3 * i + 1] - ref[3 * i + 1],
                         dz = x[3 * i + 2] - ref[3 * i + 2];
            const double move2 = dx * dx + dy * dy + dz * dz;
            max_move2 = move2 > max_move2 ? move2 : max_move2;
        }
    }
    double wall_move2 = 0;
    for (std::size_t k = 0; k < walls.size(); ++k) {
        walls[k].point += walls[k].velocity * dt;
        wall_move2 = std::max(wall_move2, norm2(walls[k].point - wall_reference_point_[k]));
    }
    if (too_fast > 0) {
        bool finite = true;
        for (std::size_t i = 0; i < n; ++i)
            finite = finite && std::isfinite(norm2(velocity[i]) + norm2(position[i]));
        throw InstabilityError(
            step_,
            finite ? "a ball moved more than 25% of the smallest radius in one step (time step " +
                         format_seconds(dt) + " too large?)"
                   : "NaN or infinite ball position/velocity");
    }
    time_ += dt;
    ++step_;
    if (profiling_) profile_.integration += seconds_since(t0);
    if (max_move2 > half_skin2 || wall_move2 > half_skin2)
        rebuild_neighbours();
    else if (step_ % kTimeStepRefreshSteps == 0)
        refresh_time_step();
    compute_forces(dt);
    t0 = Clock::now();
    if (track_dissipation_)
        any_fixed_ ? finish_step<true, true>() : finish_step<true, false>();
    else
        any_fixed_ ? finish_step<false, true>() : finish_step<false, false>();
    if (profiling_) profile_.integration += seconds_since(t0);
}

double Scene::kinetic_energy() const {
    double e = 0;
    for (std::size_t i = 0; i < position.size(); ++i)
        e += 0.5 * mass[i] * norm2(velocity[i]) + 0.5 * inertia[i] * norm2(spin[i]);
    return e;
}

double Scene::strain_energy() const {
    double e = 0;
    for (const auto& law : laws_)
        if (law) e = law->add_strain_energy(position, e);
    for (std::size_t k = 0; k < pairs_.size(); ++k) {
        const int a = pairs_.a[k], b = pairs_.b[k];
        const double sum = radius[a] + radius[b];
        const double dist = norm(position[b] - position[a]);
        if (dist < sum)
            e += LinearContact::strain_energy(pairs_.params(k), sum - dist,
                                              {pairs_.fsx[k], pairs_.fsy[k], pairs_.fsz[k]});
    }
    for (std::size_t w = 0; w < walls.size(); ++w)
        for (int i : wall_candidates_[w]) {
            const double overlap = radius[i] - dot(position[i] - walls[w].point, walls[w].normal);
            if (overlap > 0)
                e += LinearContact::strain_energy(wall_params_[i], overlap, wall_shear_[w][i]);
        }
    return e;
}

bool Scene::wall_contact_sliding(int wall, int ball) const {
    return wall_sliding_[wall][ball] != 0;
}

Scene::ContactForces Scene::contact_forces() const {
    ContactForces out;
    for (std::size_t k = 0; k < pairs_.size(); ++k) {
        if (pairs_.touching[k] == 0) continue;
        const int a = pairs_.a[k], b = pairs_.b[k];
        const double overlap = pairs_.sum_radii[k] - norm(position[b] - position[a]);
        if (!(overlap > 0)) continue;
        out.a.push_back(a);
        out.b.push_back(b);
        out.normal_n.push_back(pairs_.kn[k] * overlap);
        out.shear_n.push_back(std::sqrt(pairs_.fsx[k] * pairs_.fsx[k] +
                                        pairs_.fsy[k] * pairs_.fsy[k] +
                                        pairs_.fsz[k] * pairs_.fsz[k]));
    }
    return out;
}

}  // namespace rftdem::dem
