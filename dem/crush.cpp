#include "dem/crush.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <optional>
#include <stdexcept>

#include <fmt/format.h>

#include "dem/scene.hpp"
#include "dem/vtk.hpp"

namespace rftdem::dem {

namespace {
void check_settings(const Specimen& sp, const Material& mat, const BondProperties& bp,
                    const CrushSettings& cs) {
    const std::size_t nb = sp.bond_count();
    if (bp.modulus_pa.size() != nb || bp.tensile_strength_pa.size() != nb ||
        bp.cohesion_pa.size() != nb || bp.friction_angle_rad.size() != nb)
        throw std::invalid_argument("crush: bond property arrays must have one entry per bond (" +
                                    std::to_string(nb) + ")");
    if (sp.ball_count() == 0) throw std::invalid_argument("crush: empty specimen");
    if (!(cs.plate_velocity_m_per_s > 0))
        throw std::invalid_argument("crush: plate velocity must be > 0");
    if (!(cs.elastic_speedup >= 1))
        throw std::invalid_argument("crush: elastic_speedup must be >= 1");
    if (!(cs.failure_drop_fraction > 0 && cs.failure_drop_fraction < 1))
        throw std::invalid_argument("crush: failure drop fraction must be in (0,1)");
    if (!(cs.max_displacement_ratio > 0 && cs.max_displacement_ratio < 1))
        throw std::invalid_argument("crush: max displacement ratio must be in (0,1)");
    if (!(cs.time_step_safety > 0) && !(cs.fixed_time_step_s > 0))
        throw std::invalid_argument("crush: time step safety must be > 0");
    if (cs.curve_samples < 2) throw std::invalid_argument("crush: curve_samples must be >= 2");
    if (!(mat.rotational_inertia_scale >= 1 && mat.rotational_inertia_scale <= 1e3))
        throw std::invalid_argument("crush: rotational inertia scale must be in [1, 1000]");
}
}  // namespace

CrushResult crush(const Specimen& sp, const Material& mat, const BondProperties& bp,
                  const CrushSettings& cs) {
    check_settings(sp, mat, bp, cs);
    const auto t_start = std::chrono::steady_clock::now();
    ContactSettings contact;
    contact.ball_modulus_pa = mat.ball_modulus_pa;
    contact.ball_stiffness_ratio = mat.ball_stiffness_ratio;
    contact.friction_coefficient = mat.friction_coefficient;
    contact.local_damping = mat.local_damping;
    Scene scene(contact);
    double zmin = 1e300, zmax = -1e300;
    for (std::size_t i = 0; i < sp.ball_count(); ++i) {
        const int ball =
            scene.add_ball({sp.x[i], sp.y[i], sp.z[i]}, sp.radius[i], mat.density_kg_m3);
        scene.inertia[static_cast<std::size_t>(ball)] *= mat.rotational_inertia_scale;
        zmin = std::min(zmin, sp.z[i] - sp.radius[i]);
        zmax = std::max(zmax, sp.z[i] + sp.radius[i]);
    }
    scene.set_bond_law_settings(mat.bond_law_settings);
    for (std::size_t k = 0; k < sp.bond_count(); ++k) {
        BondSpec b;
        b.modulus_pa = bp.modulus_pa[k];
        b.stiffness_ratio = mat.bond_stiffness_ratio;
        b.radius_multiplier = mat.bond_radius_multiplier;
        b.moment_factor = mat.moment_contribution_factor;
        b.tensile_strength_pa = bp.tensile_strength_pa[k];
        b.cohesion_pa = bp.cohesion_pa[k];
        b.friction_angle_rad = bp.friction_angle_rad[k];
        b.law = mat.bond_law;
        scene.add_bond(sp.bond_a[k], sp.bond_b[k], b);
    }
    const double v = cs.plate_velocity_m_per_s, d = sp.diameter_m;
    scene.add_wall({0, 0, zmin}, {0, 0, 1});       // bottom plate, fixed
    const bool speedup = cs.elastic_speedup != 1;  // 1: the plain crush, bit for bit
    const int top = scene.add_wall({0, 0, zmax}, {0, 0, -1},
                                   {0, 0, -v * cs.elastic_speedup});  // top plate, moving down
    scene.set_time_step_safety(cs.time_step_safety);
    scene.set_fixed_time_step(cs.fixed_time_step_s);
    scene.set_profiling(cs.profile);
    scene.set_bond_prefetch(cs.bond_prefetch);
    scene.set_padded_sums(cs.padded_sums);
    scene.initialize();

    CrushResult r;
    r.ball_count = static_cast<int>(sp.ball_count());
    r.bonds_total = static_cast<int>(sp.bond_count());
    r.time_step_s = scene.time_step();
    const double initial_energy = scene.kinetic_energy() + scene.strain_energy();
    double plate_work = 0, running_max = 0;
    std::int64_t stride = 1;
    std::vector<double> cd, cf;
    const std::size_t capacity = static_cast<std::size_t>(cs.curve_samples);
    cd.reserve(capacity + 1);
    cf.reserve(capacity + 1);
    // ParaView moments: the listed ratios and the regular interval, merged and in order.
    std::vector<double> vtk_marks = cs.vtk_displacement_ratios;
    if (cs.vtk_interval_ratio > 0)
        for (int k = 0; k * cs.vtk_interval_ratio <= cs.max_displacement_ratio + 1e-12; ++k)
            vtk_marks.push_back(k * cs.vtk_interval_ratio);
    std::sort(vtk_marks.begin(), vtk_marks.end());
    vtk_marks.erase(std::unique(vtk_marks.begin(), vtk_marks.end(),
                                [](double a, double b) { return std::abs(a - b) < 1e-9; }),
                    vtk_marks.end());
    std::size_t next_vtk = 0;
    const bool vtk = !cs.vtk_directory.empty();
    std::optional<VtkSeries> series;
    if (vtk) series.emplace(cs.vtk_directory);
    // A moment for ParaView, with each ball's displacement since the start of loading.
    const std::vector<Vec3> start = vtk ? scene.position : std::vector<Vec3>{};
    auto take = [&](std::string tag, double disp_m, double force_n) {
        Snapshot s = capture(scene, sp.coefficient, std::move(tag), disp_m, force_n);
        s.displacement.resize(start.size());
        for (std::size_t i = 0; i < start.size(); ++i) s.displacement[i] = s.position[i] - start[i];
        return s;
    };
    // The peak is known only once the force has fallen, so the state at the running maximum is
    // kept, copied at most every vtk_peak_stride steps (its own force is in its field data and
    // in moments.csv).
    const std::int64_t peak_stride = std::max<std::int64_t>(1, cs.vtk_peak_stride);
    std::optional<Snapshot> peak_snapshot;
    std::int64_t peak_captured_step = -peak_stride;
    const double max_disp = cs.max_displacement_ratio * d,
                 arm_disp = cs.failure_arm_displacement_ratio * d;
    const double min_breaks =
        std::max(1.0, cs.failure_min_broken_fraction * static_cast<double>(sp.bond_count()));
    auto unstable = [&](const char* what, double energy, double budget) {
        char msg[200];
        std::snprintf(
            msg, sizeof msg,
            "%s %.3e J exceeds 1.5 x (initial energy + plate work) = %.3e J (time step %.3e s)",
            what, energy, budget, scene.time_step());
        throw InstabilityError(scene.steps_done(), msg);
    };
    // The damping loss is counted as Scene::damping_activity does: within a few per cent of the
    // true loss in a stable run, far above it once the time step is beyond the stability limit.
    auto check_total = [&](double budget) {
        const double e =
            scene.last_kinetic_energy() + scene.strain_energy() + scene.damping_activity();
        if (!(e <= budget)) unstable("kinetic + strain energy + damping loss", e, budget);
    };
    // The plate's travel: v t at one speed; summed step by step when it slows at the first
    // break. Each break's travel is interpolated within its step.
    double travel = 0;
    std::vector<double> break_travel;
    while (true) {
        const double dt = scene.time_step();
        const double t_before = scene.time_s(), speed = -scene.walls[top].velocity.z;
        const std::size_t breaks_before = scene.breaks.size();
        scene.step();
        r.time_step_s = std::min(r.time_step_s, scene.time_step());
        // Plate force: what the balls push on the top plate (upwards positive).
        const double f = scene.walls[top].force_on_wall.z;
        for (const Wall& w : scene.walls) plate_work -= dot(w.force_on_wall, w.velocity) * dt;
        const double before = travel;
        travel = speedup ? travel + speed * dt : v * scene.time_s();
        for (std::size_t k = breaks_before; k < scene.breaks.size(); ++k)
            break_travel.push_back(speedup ? before + speed * (scene.breaks[k].time_s - t_before)
                                           : v * scene.breaks[k].time_s);
        if (speedup && !scene.breaks.empty()) scene.walls[top].velocity = {0, 0, -v};
        const double disp = travel;
        // The peak is the particle's once the plate has moved the arming distance: a start-up
        // spike of the first plate contacts (stiff contacts, a few nm of travel) is not a peak.
        if (disp > arm_disp && f > running_max) {
            running_max = f;
            r.peak_force_n = f;
            r.displacement_at_peak_m = disp;
            if (vtk && cs.vtk_at_peak && scene.steps_done() - peak_captured_step >= peak_stride) {
                peak_snapshot = take("peak", disp, f);
                peak_captured_step = scene.steps_done();
            }
        }
        if (scene.steps_done() % stride == 0) {
            cd.push_back(disp);
            cf.push_back(f);
            if (cd.size() >= capacity) {  // keep every other sample, double the stride
                std::size_t k = 0;
                for (std::size_t i = 0; i < cd.size(); i += 2, ++k) {
                    cd[k] = cd[i];
                    cf[k] = cf[i];
                }
                cd.resize(k);
                cf.resize(k);
                stride *= 2;
            }
        }
        if (cs.progress && scene.steps_done() % cs.progress_stride == 0)
            cs.progress(disp / d, f, running_max);
        if (vtk)
            for (; next_vtk < vtk_marks.size() && disp >= vtk_marks[next_vtk] * d; ++next_vtk)
                series->add(take(fmt::format("d{:.4f}", vtk_marks[next_vtk]), disp, f));
        // docs/model.md 3: no silent number from an unstable run. The plates are the only
        // source of energy: what the balls hold (kinetic, checked every step, and strain,
        // every 128 steps and at the stop) plus what the damping has removed can never
        // exceed the initial energy plus the plate work (friction and bond breakage only
        // dissipate more). A violently unstable mode breaks this by orders of magnitude within
        // a few steps; a marginally unstable one, whose growth the damping eats, shows as a
        // damping loss the plates never paid for. A stable run stays below it by the
        // dissipation of friction and breakage.
        const double budget = 1.5 * (initial_energy + plate_work) + 1e-15;
        const double moving = scene.last_kinetic_energy() + scene.damping_activity();
        if (!(moving <= budget)) unstable("kinetic energy + damping loss", moving, budget);
        if (scene.steps_done() % 128 == 0) check_total(budget);
        if (disp > arm_disp && f < cs.failure_drop_fraction * running_max) {
            if (static_cast<double>(scene.breaks.size()) >= min_breaks) {
                r.failed_by_drop = true;
                r.stop_reason = "force drop";
                break;
            }
            // Not a fracture: count it once and keep loading from the new level.
            ++r.drops_without_breaks;
            running_max = f;
        }
        if (disp >= max_disp) {
            r.stop_reason = "displacement limit";
            break;
        }
        if (scene.steps_done() >= cs.max_steps) {
            r.stop_reason = "step limit";
            break;
        }
    }
    check_total(1.5 * (initial_energy + plate_work) + 1e-15);
    if (vtk && cs.vtk_at_stop)
        series->add(
            take(r.failed_by_drop ? "failure" : "stop", travel, scene.walls[top].force_on_wall.z));
    if (peak_snapshot) series->add(*peak_snapshot);
    r.steps = scene.steps_done();
    r.curve_displacement_m = std::move(cd);
    r.curve_force_n = std::move(cf);
    const double d_mm = d * 1e3;
    r.crushing_strength_mpa = r.peak_force_n / (d_mm * d_mm);
    for (std::size_t k = 0; k < scene.breaks.size(); ++k) {
        const BondEvent& e = scene.breaks[k];
        r.breaks.push_back({e.step, e.time_s, break_travel[k], e.position.x, e.position.y,
                            e.position.z, e.tension, e.bond});
        (e.tension ? r.bonds_broken_tension : r.bonds_broken_shear)++;
    }
    const auto& p = scene.profile();
    r.profile_bonds_s = p.bonds;
    r.profile_contacts_s = p.contacts;
    r.profile_walls_s = p.walls;
    r.profile_search_s = p.search;
    r.profile_integration_s = p.integration;
    r.neighbour_rebuilds = scene.neighbour_rebuilds();
    r.wall_seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
    return r;
}

}  // namespace rftdem::dem
