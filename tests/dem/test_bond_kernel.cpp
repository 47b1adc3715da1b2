// The vectorised bond kernel (ParallelBond::update_all, four passes over blocks of 128 bonds,
// branch-free) against the scalar statement of the same law (ParallelBond::update, failure):
// random bonded pairs in random motion, one step each, every state component, failure mode,
// force and torque compared. The scalar law is the readable reference; the kernel must be
// the same arithmetic up to round-off.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <numbers>
#include <vector>

#include "dem/parallel_bond.hpp"

using namespace rftdem::dem;

namespace {

struct Rng {  // SplitMix64: deterministic, platform-independent
    std::uint64_t s;
    double uniform(double lo, double hi) {
        std::uint64_t z = (s += 0x9e3779b97f4a7c15ULL);
        z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
        z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
        z ^= z >> 31;
        return lo + (hi - lo) * (static_cast<double>(z >> 11) * 0x1.0p-53);
    }
    Vec3 vec(double scale) {
        return {uniform(-scale, scale), uniform(-scale, scale), uniform(-scale, scale)};
    }
};

Vec3 tangential(const Vec3& v, const Vec3& n) { return v - n * dot(v, n); }

double rel(const Vec3& a, const Vec3& b, double scale) { return std::sqrt(norm2(a - b)) / scale; }

}  // namespace

TEST_CASE("bond kernel equals the scalar law, bond by bond", "[dem][bond]") {
    // 300 pairs (three blocks, the last partial), each with its own balls so the scatter of
    // one pair does not touch another's. Radii 30-40 um, centres at the rest distance
    // stretched or compressed by up to 3e-3, velocities 0.1 m/s, spins 3000 rad/s, a random
    // stored state (shear force, moments) and strengths spread so that some bonds break in
    // tension, some in shear and most hold.
    constexpr int kPairs = 300;
    constexpr double dt = 2e-8;
    Rng rng{12345};
    ParallelBond::Batch batch;
    std::vector<double> pos(6 * kPairs), vel(6 * kPairs), spin(6 * kPairs);
    std::vector<ParallelBond::Params> params;
    std::vector<ParallelBond::State> states;
    std::vector<double> ra(kPairs), rb(kPairs);
    const LinearContact::Params contact{1e5, 1e5, 0.5};
    for (int k = 0; k < kPairs; ++k) {
        ra[k] = rng.uniform(30e-6, 40e-6);
        rb[k] = rng.uniform(30e-6, 40e-6);
        const double rest =
            1.02 * (ra[k] + rb[k]);  // a small gap: the pair's contact does not touch
        Vec3 n = rng.vec(1.0);
        n = n * (1.0 / std::sqrt(norm2(n)));
        const Vec3 xa = rng.vec(1e-3), xb = xa + n * (rest * (1 + rng.uniform(-3e-3, 3e-3)));
        const Vec3 va = rng.vec(0.1), vb = rng.vec(0.1), wa = rng.vec(3000), wb = rng.vec(3000);
        for (int c = 0; c < 3; ++c) {
            const double xa_c[3] = {xa.x, xa.y, xa.z}, xb_c[3] = {xb.x, xb.y, xb.z};
            const double va_c[3] = {va.x, va.y, va.z}, vb_c[3] = {vb.x, vb.y, vb.z};
            const double wa_c[3] = {wa.x, wa.y, wa.z}, wb_c[3] = {wb.x, wb.y, wb.z};
            pos[6 * k + c] = xa_c[c];
            pos[6 * k + 3 + c] = xb_c[c];
            vel[6 * k + c] = va_c[c];
            vel[6 * k + 3 + c] = vb_c[c];
            spin[6 * k + c] = wa_c[c];
            spin[6 * k + 3 + c] = wb_c[c];
        }
        const auto p =
            ParallelBond::make(ra[k], rb[k], rest, 2.3e9, 1.0, 1.0, 1.0, rng.uniform(5e6, 1e8),
                               rng.uniform(5e6, 1e8), rng.uniform(0, 0.7));
        // the stored state: the normal of the last step slightly off the current one
        ParallelBond::State s;
        Vec3 n_old = n + rng.vec(1e-3);
        n_old = n_old * (1.0 / std::sqrt(norm2(n_old)));
        s.normal = n_old;
        s.shear_force = tangential(rng.vec(0.05), n_old);
        s.bending_moment = tangential(rng.vec(2e-7), n_old);
        s.twist_moment_nm = rng.uniform(-1e-7, 1e-7);
        batch.push(2 * k, 2 * k + 1, k, ra[k], rb[k], p, s, contact);
        params.push_back(p);
        states.push_back(s);
    }
    // The prefetch asks the memory for the next block early and changes no number: the same
    // step with it, on a copy of the batch (three blocks: it fires for the first two), must give
    // every field, failure code, force and torque bit for bit.
    ParallelBond::Batch prefetched = batch;
    std::vector<double> force(6 * kPairs, 0.0), torque(6 * kPairs, 0.0);
    std::vector<double> force_p(6 * kPairs, 0.0), torque_p(6 * kPairs, 0.0);
    const int failures = ParallelBond::update_all(batch, pos.data(), vel.data(), spin.data(), dt,
                                                  force.data(), torque.data());
    const int failures_p = ParallelBond::update_all(prefetched, pos.data(), vel.data(), spin.data(),
                                                    dt, force_p.data(), torque_p.data(), true);
    // byte for byte (== on doubles would take -0.0 for 0.0)
    auto same_bytes = [](const auto& x, const auto& y) {
        return x.size() == y.size() &&
               std::memcmp(x.data(), y.data(), x.size() * sizeof(x[0])) == 0;
    };
    CHECK(failures_p == failures);
    CHECK(prefetched.failure == batch.failure);
    CHECK(same_bytes(prefetched.data, batch.data));
    CHECK(same_bytes(force_p, force));
    CHECK(same_bytes(torque_p, torque));

    int tension = 0, shear = 0;
    for (int k = 0; k < kPairs; ++k) {
        auto at = [&](const std::vector<double>& v, int ball) {
            return Vec3{v[3 * ball], v[3 * ball + 1], v[3 * ball + 2]};
        };
        const Vec3 xa = at(pos, 2 * k), xb = at(pos, 2 * k + 1);
        const Vec3 va = at(vel, 2 * k), vb = at(vel, 2 * k + 1), wa = at(spin, 2 * k),
                   wb = at(spin, 2 * k + 1);
        // The scalar law's inputs, from their definitions (docs/model.md 2): the contact point
        // midway in the gap, arms la and lb along the normal.
        const Vec3 d = xb - xa;
        const double dist = std::sqrt(norm2(d));
        const Vec3 n = d * (1 / dist);
        const double la = 0.5 * dist + 0.5 * (ra[k] - rb[k]),
                     lb = 0.5 * dist - 0.5 * (ra[k] - rb[k]);
        const Vec3 vrel = vb + cross(wb, n * -lb) - va - cross(wa, n * la);
        const Vec3 shear_increment = tangential(vrel, n) * dt;
        ParallelBond::State s = states[k];
        ParallelBond::update(params[k], s, n, dist, shear_increment, (wb - wa) * dt,
                             0.5 * dot(wa + wb, n) * dt);
        const auto mode = ParallelBond::failure(params[k], s);
        const int expected = mode == ParallelBond::Failure::tension ? 1
                             : mode == ParallelBond::Failure::shear ? 2
                                                                    : 0;
        REQUIRE(static_cast<int>(batch.failure[k]) == expected);
        tension += expected == 1;
        shear += expected == 2;

        // The carried and updated state, to round-off of its own magnitude.
        const auto got = batch.state(static_cast<std::size_t>(k), dist);
        CHECK(got.normal_force_n == Approx(s.normal_force_n).epsilon(1e-12));
        CHECK(rel(got.shear_force, s.shear_force, std::sqrt(norm2(s.shear_force)) + 1e-30) < 1e-10);
        CHECK(rel(got.bending_moment, s.bending_moment,
                  std::sqrt(norm2(s.bending_moment)) + 1e-30) < 1e-10);
        CHECK(got.twist_moment_nm == Approx(s.twist_moment_nm).epsilon(1e-12));
        CHECK(rel(got.normal, n, 1.0) < 1e-14);

        // Forces and torques: an intact bond pushes B with F_s - F_n n and turns it by its
        // moments plus the lever of F_s; A gets the opposite force. A broken one applies
        // nothing (its pair's contact does not touch here).
        const double on = expected == 0 ? 1.0 : 0.0;
        const Vec3 fb = (s.shear_force - n * s.normal_force_n) * on;
        const Vec3 moment = (s.bending_moment + n * s.twist_moment_nm) * on;
        const Vec3 tb = moment + cross(n * -lb, s.shear_force * on);
        const Vec3 ta = moment * -1.0 - cross(n * la, s.shear_force * on);
        const double fscale = std::abs(s.normal_force_n) + std::sqrt(norm2(s.shear_force)) + 1e-30;
        const double tscale = std::sqrt(norm2(s.bending_moment)) + std::abs(s.twist_moment_nm) +
                              dist * std::sqrt(norm2(s.shear_force)) + 1e-30;
        CHECK(rel(at(force, 2 * k + 1), fb, fscale) < 1e-10);
        CHECK(rel(at(force, 2 * k), fb * -1.0, fscale) < 1e-10);
        CHECK(rel(at(torque, 2 * k + 1), tb, tscale) < 1e-10);
        CHECK(rel(at(torque, 2 * k), ta, tscale) < 1e-10);
    }
    CHECK(failures == tension + shear);
    // The draw must exercise every branch of the law.
    CHECK(tension > 0);
    CHECK(shear > 0);
    CHECK(tension + shear < kPairs / 2);

    // Only a block with a failure writes failure codes, so a step after one must clear what the
    // last left. With every strength out of reach the same bonds cannot fail again: no code
    // may stay set, even when the failed bonds were not removed in between.
    for (std::size_t k = 0; k < batch.size(); ++k) {
        batch.at(ParallelBond::Batch::kTensile, k) = 1e300;
        batch.at(ParallelBond::Batch::kCohesion, k) = 1e300;
    }
    REQUIRE(ParallelBond::update_all(batch, pos.data(), vel.data(), spin.data(), dt, force.data(),
                                     torque.data()) == 0);
    CHECK(std::count(batch.failure.begin(), batch.failure.end(), std::uint8_t{0}) ==
          static_cast<std::ptrdiff_t>(batch.size()));
}

TEST_CASE("the padded scatter gives the plain scatter's sums bit for bit", "[dem][bond]") {
    // Balls shared as in a packing: each of the first 203 balls bonded to a few of the next
    // six, listed under the smaller ball (runs of slots on one ball a, and a ball b met again a
    // few slots later), several blocks with a partial group of eight at the end. The bonds
    // reach 203 balls, so the padding's copies have a tail of three, and the last three of the
    // 206 take no bond: their sums must stay as they came. The incoming sums are not zero (the
    // scatter adds to what is there). Where the build has AVX2 or AVX-512 the kernel adds into
    // padded 256-bit records; the plain scatter adds component by component. Same additions in the
    // same order: same bytes. (Without AVX2 both runs take the plain scatter.)
    constexpr int kBalls = 206, kBonded = 203;
    constexpr double dt = 2e-8;
    Rng rng{778};
    std::vector<double> pos(3 * kBalls), vel(3 * kBalls), spin(3 * kBalls), radius(kBalls);
    for (int i = 0; i < kBalls; ++i) {
        radius[i] = rng.uniform(30e-6, 40e-6);
        const Vec3 x{i * 60e-6 + rng.uniform(-5e-6, 5e-6), rng.uniform(-60e-6, 60e-6),
                     rng.uniform(-60e-6, 60e-6)};
        const Vec3 v = rng.vec(0.1), w = rng.vec(3000);
        const double xc[3] = {x.x, x.y, x.z}, vc[3] = {v.x, v.y, v.z}, wc[3] = {w.x, w.y, w.z};
        for (int c = 0; c < 3; ++c) {
            pos[3 * i + c] = xc[c];
            vel[3 * i + c] = vc[c];
            spin[3 * i + c] = wc[c];
        }
    }
    ParallelBond::Batch batch;
    const LinearContact::Params contact{1e5, 1e5, 0.5};
    int bonds = 0;
    for (int a = 0; a < kBonded; ++a)
        for (int b = a + 1; b <= std::min(a + 6, kBonded - 1); ++b) {
            if (rng.uniform(0, 1) < 0.45) continue;
            const Vec3 d{pos[3 * b] - pos[3 * a], pos[3 * b + 1] - pos[3 * a + 1],
                         pos[3 * b + 2] - pos[3 * a + 2]};
            const double dist = std::sqrt(norm2(d));
            const auto p = ParallelBond::make(
                radius[a], radius[b], dist * (1 + rng.uniform(-3e-3, 3e-3)), 2.3e9, 1.0, 1.0, 1.0,
                rng.uniform(5e6, 1e8), rng.uniform(5e6, 1e8), rng.uniform(0, 0.7));
            ParallelBond::State s;
            s.normal = d * (1 / dist);
            batch.push(a, b, bonds++, radius[a], radius[b], p, s, contact);
        }
    REQUIRE(bonds > 4 * ParallelBond::Batch::kBlock);
    REQUIRE(bonds % 8 != 0);
    REQUIRE(batch.ball_count == kBonded);
    REQUIRE(batch.ball_count % 8 != 0);
    ParallelBond::Batch plain = batch;
    plain.padded_scatter = false;
    std::vector<double> force(3 * kBalls), torque(3 * kBalls);
    for (int q = 0; q < 3 * kBalls; ++q) {
        force[q] = rng.uniform(-1e-3, 1e-3);
        torque[q] = rng.uniform(-1e-9, 1e-9);
    }
    const std::vector<double> force_in = force, torque_in = torque;
    std::vector<double> force_plain = force, torque_plain = torque;
    auto same_bytes = [](const auto& x, const auto& y) {
        return x.size() == y.size() &&
               std::memcmp(x.data(), y.data(), x.size() * sizeof(x[0])) == 0;
    };
    for (int step = 0; step < 3; ++step) {  // the padded sums start again at each step
        const int failures = ParallelBond::update_all(batch, pos.data(), vel.data(), spin.data(),
                                                      dt, force.data(), torque.data());
        const int failures_plain =
            ParallelBond::update_all(plain, pos.data(), vel.data(), spin.data(), dt,
                                     force_plain.data(), torque_plain.data());
        CHECK(failures == failures_plain);
        CHECK(batch.failure == plain.failure);
        CHECK(same_bytes(batch.data, plain.data));
        CHECK(same_bytes(force, force_plain));
        CHECK(same_bytes(torque, torque_plain));
    }
    // the sums did change where bonds act, and not on the balls without one
    CHECK(force[3 * 100] != force_in[3 * 100]);
    for (int q = 3 * kBonded; q < 3 * kBalls; ++q) {
        CHECK(force[q] == force_in[q]);
        CHECK(torque[q] == torque_in[q]);
    }
}

TEST_CASE("the prefetch choice keeps the faster way, by the median of its trials", "[dem][bond]") {
    using Choice = PrefetchChoice;
    // Feeds one period: the trial calls take `on` or `off` seconds as next() says (one call of
    // each kind `spike` times slower, a neighbour's interruption), the rest 1 s.
    auto period = [](Choice& c, double on, double off, double spike) {
        for (std::int64_t call = 0; call < Choice::kPeriod; ++call) {
            const bool trial = call < 2 * Choice::kTrials;
            REQUIRE(c.trial() == trial);
            if (trial) REQUIRE(c.next() == (call % 2 == 0));  // alternating, prefetch first
            if (!trial) REQUIRE(c.next() == c.chosen());      // the choice for the rest
            const double t = !trial ? 1.0 : c.next() ? on : off;
            c.took(call == 2 || call == 5 ? t * spike : t);
        }
    };
    Choice c;
    CHECK_FALSE(c.chosen());   // before any trial: no prefetch
    period(c, 0.8, 1.0, 1.0);  // prefetching 20 % faster: kept
    CHECK(c.chosen());
    period(c, 1.0, 0.8, 1.0);  // the cache changed, now it costs: dropped at the next trials
    CHECK_FALSE(c.chosen());
    // Within the margin (3 %) the cheaper code wins: 2 % faster is not enough, whether the
    // prefetch was off or on before.
    period(c, 0.98, 1.0, 1.0);
    CHECK_FALSE(c.chosen());
    period(c, 0.8, 1.0, 1.0);
    REQUIRE(c.chosen());
    period(c, 0.98, 1.0, 1.0);
    CHECK_FALSE(c.chosen());
    // A median, not a mean: one call each way 50 times slower does not flip the choice.
    period(c, 0.8, 1.0, 50.0);
    CHECK(c.chosen());
    period(c, 1.0, 0.8, 50.0);
    CHECK_FALSE(c.chosen());
}
