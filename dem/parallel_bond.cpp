// The vectorised step-loop kernel of the ParallelBond law (see parallel_bond.hpp for the
// equations). GCC auto-vectorises the loops with -march=native; `omp simd` would privatise the
// Vec3 temporaries into per-lane arrays and block it. Where the processor has AVX2 or AVX-512,
// the balls' data reach pass (1) by loads and a transpose of a group of slots (four or eight, the
// vector's lanes), and the scatter of pass (4) adds 256-bit records into padded sums (below).
// These are the hand-written parts; without AVX2 the compiler's own code reads and adds them.
#include "dem/parallel_bond.hpp"

#include <algorithm>
#include <chrono>
#if defined(__AVX2__)
#include <immintrin.h>
#endif

namespace rftdem::dem {

namespace {

// Pass (1)'s kinematics of one slot from its balls' data, shared by both ways of reading them
// (gathers, or the rows of the AVX2 and AVX-512 transposes below): the same expressions, so the
// same numbers either way.
struct Kinematics {
    double *nx, *ny, *nz, *dist, *sx, *sy, *sz, *rx, *ry, *rz, *tw;
};
[[gnu::always_inline]] inline void kinematics(const Vec3& pa, const Vec3& pb, const Vec3& va,
                                              const Vec3& vb, const Vec3& wa, const Vec3& wb,
                                              double hrd, double dt, const Kinematics& t, int j) {
    const Vec3 d = pb - pa;
    const double dist = std::sqrt(dot(d, d));
    const Vec3 nrm = d * (1.0 / dist);
    // contact point in the middle of the gap: arms la n from A and -lb n from B
    const double la = 0.5 * dist + hrd, lb = 0.5 * dist - hrd;
    // v_B + w_B x (-lb n) - v_A - w_A x (la n)
    const Vec3 vrel = vb - va - cross(wb * lb + wa * la, nrm);
    const Vec3 shear_increment = (vrel - nrm * dot(vrel, nrm)) * dt;
    const Vec3 rotation_increment = (wb - wa) * dt;
    t.nx[j] = nrm.x;
    t.ny[j] = nrm.y;
    t.nz[j] = nrm.z;
    t.dist[j] = dist;
    t.sx[j] = shear_increment.x;
    t.sy[j] = shear_increment.y;
    t.sz[j] = shear_increment.z;
    t.rx[j] = rotation_increment.x;
    t.ry[j] = rotation_increment.y;
    t.rz[j] = rotation_increment.z;
    t.tw[j] = 0.5 * dot(wa + wb, nrm) * dt;
}

#if defined(__AVX512F__) && defined(__AVX512VL__)
// Eight balls' x, y, z (three consecutive doubles at src + at[i]) into rows x, y, z of eight
// lanes: eight masked 256-bit loads (the fourth lane is never read, so the last ball's data
// needs no padding) and a 4 x 8 transpose. On the AVX-512 processors measured a gather of
// eight lanes costs several times the loads and shuffles that replace it.
inline void transpose8(const double* __restrict src, const std::int64_t* __restrict at,
                       double* __restrict x, double* __restrict y, double* __restrict z) {
    constexpr __mmask8 kXyz = 0x7;
    const auto pair = [&](int lo, int hi) {  // ball lo in the lower half, ball hi in the upper
        return _mm512_insertf64x4(_mm512_castpd256_pd512(_mm256_maskz_loadu_pd(kXyz, src + at[lo])),
                                  _mm256_maskz_loadu_pd(kXyz, src + at[hi]), 1);
    };
    const __m512d r0 = pair(0, 4), r1 = pair(1, 5), r2 = pair(2, 6), r3 = pair(3, 7);
    // r_p = x_p y_p z_p 0 | x_p+4 y_p+4 z_p+4 0
    const __m512d xz01 = _mm512_unpacklo_pd(r0, r1);  // x0 x1 z0 z1 | x4 x5 z4 z5
    const __m512d y01 = _mm512_unpackhi_pd(r0, r1);   // y0 y1 0 0 | y4 y5 0 0
    const __m512d xz23 = _mm512_unpacklo_pd(r2, r3);  // x2 x3 z2 z3 | x6 x7 z6 z7
    const __m512d y23 = _mm512_unpackhi_pd(r2, r3);
    const __m512i first = _mm512_setr_epi64(0, 1, 8, 9, 4, 5, 12, 13);
    const __m512i second = _mm512_setr_epi64(2, 3, 10, 11, 6, 7, 14, 15);
    _mm512_store_pd(x, _mm512_permutex2var_pd(xz01, first, xz23));
    _mm512_store_pd(y, _mm512_permutex2var_pd(y01, first, y23));
    _mm512_store_pd(z, _mm512_permutex2var_pd(xz01, second, xz23));
}

// The reverse: rows x, y, z of eight slots into eight records (x, y, z, 0), one per slot, for
// the scatter's 256-bit adds into the padded sums (four unpacks and four two-source permutes,
// then the upper halves). Lane 3 is +0: the pad lane's sums are never read.
inline void records8(const double* __restrict x, const double* __restrict y,
                     const double* __restrict z, __m256d* __restrict r) {
    const __m512d vx = _mm512_load_pd(x), vy = _mm512_load_pd(y), vz = _mm512_load_pd(z);
    const __m512d zero = _mm512_setzero_pd();
    const __m512d xy_even = _mm512_unpacklo_pd(vx, vy);   // x0 y0 x2 y2 | x4 y4 x6 y6
    const __m512d xy_odd = _mm512_unpackhi_pd(vx, vy);    // x1 y1 x3 y3 | x5 y5 x7 y7
    const __m512d z_even = _mm512_unpacklo_pd(vz, zero);  // z0 0 z2 0 | z4 0 z6 0
    const __m512d z_odd = _mm512_unpackhi_pd(vz, zero);
    const __m512i low = _mm512_setr_epi64(0, 1, 8, 9, 2, 3, 10, 11);     // records 0|2 (1|3)
    const __m512i high = _mm512_setr_epi64(4, 5, 12, 13, 6, 7, 14, 15);  // records 4|6 (5|7)
    const __m512d r02 = _mm512_permutex2var_pd(xy_even, low, z_even);
    const __m512d r46 = _mm512_permutex2var_pd(xy_even, high, z_even);
    const __m512d r13 = _mm512_permutex2var_pd(xy_odd, low, z_odd);
    const __m512d r57 = _mm512_permutex2var_pd(xy_odd, high, z_odd);
    r[0] = _mm512_castpd512_pd256(r02);
    r[1] = _mm512_castpd512_pd256(r13);
    r[2] = _mm512_extractf64x4_pd(r02, 1);
    r[3] = _mm512_extractf64x4_pd(r13, 1);
    r[4] = _mm512_castpd512_pd256(r46);
    r[5] = _mm512_castpd512_pd256(r57);
    r[6] = _mm512_extractf64x4_pd(r46, 1);
    r[7] = _mm512_extractf64x4_pd(r57, 1);
}

#elif defined(__AVX2__)
// Four balls' x, y, z (three consecutive doubles at src + at[i]) into rows x, y, z of four
// lanes: each ball's x and y by one 128-bit load, its z by one 64-bit load (nothing past the
// ball is read, so the last ball's data needs no padding), put together by three 128-bit
// inserts, two loads into the upper half and two unpacks. In place of three gathers: on a Zen 5
// running an AVX2 build the whole process took 0.86 of its time with them (the AVX2 processors
// themselves are not measured).
inline void transpose4(const double* __restrict src, const std::int64_t* __restrict at,
                       double* __restrict x, double* __restrict y, double* __restrict z) {
    const double *p0 = src + at[0], *p1 = src + at[1], *p2 = src + at[2], *p3 = src + at[3];
    const auto halves = [](__m128d lo, __m128d hi) {
        return _mm256_insertf128_pd(_mm256_castpd128_pd256(lo), hi, 1);
    };
    const __m256d xy02 = halves(_mm_loadu_pd(p0), _mm_loadu_pd(p2));  // x0 y0 | x2 y2
    const __m256d xy13 = halves(_mm_loadu_pd(p1), _mm_loadu_pd(p3));  // x1 y1 | x3 y3
    const __m128d z01 = _mm_loadh_pd(_mm_load_sd(p0 + 2), p1 + 2);    // z0 z1
    const __m128d z23 = _mm_loadh_pd(_mm_load_sd(p2 + 2), p3 + 2);    // z2 z3
    _mm256_store_pd(x, _mm256_unpacklo_pd(xy02, xy13));
    _mm256_store_pd(y, _mm256_unpackhi_pd(xy02, xy13));
    _mm256_store_pd(z, halves(z01, z23));
}

// The reverse: rows x, y, z of four slots into four records (x, y, z, 0), one per slot, for the
// scatter's 256-bit adds into the padded sums (four unpacks and four half swaps). Lane 3 is +0.
inline void records4(const double* __restrict x, const double* __restrict y,
                     const double* __restrict z, __m256d* __restrict r) {
    const __m256d vx = _mm256_load_pd(x), vy = _mm256_load_pd(y), vz = _mm256_load_pd(z);
    const __m256d zero = _mm256_setzero_pd();
    const __m256d xy_even = _mm256_unpacklo_pd(vx, vy);   // x0 y0 | x2 y2
    const __m256d xy_odd = _mm256_unpackhi_pd(vx, vy);    // x1 y1 | x3 y3
    const __m256d z_even = _mm256_unpacklo_pd(vz, zero);  // z0 0 | z2 0
    const __m256d z_odd = _mm256_unpackhi_pd(vz, zero);   // z1 0 | z3 0
    r[0] = _mm256_permute2f128_pd(xy_even, z_even, 0x20);
    r[1] = _mm256_permute2f128_pd(xy_odd, z_odd, 0x20);
    r[2] = _mm256_permute2f128_pd(xy_even, z_even, 0x31);
    r[3] = _mm256_permute2f128_pd(xy_odd, z_odd, 0x31);
}
#endif

#if defined(__AVX2__)
// The slots of a group, read and scattered together: the lanes of a vector of doubles.
#if defined(__AVX512F__) && defined(__AVX512VL__)
constexpr int kGroup = 8;
constexpr auto transpose_group = transpose8;
constexpr auto records_group = records8;
#else
constexpr int kGroup = 4;
constexpr auto transpose_group = transpose4;
constexpr auto records_group = records4;
#endif
#endif

// The step of update_all and update_all_padded: with f4 (and t4) null the scatter adds into the
// balls' arrays force and torque, otherwise into the padded sums f4 and t4 (AVX2 and AVX-512
// builds).
int step_kernel(ParallelBond::Batch& B, const double* __restrict pos, const double* __restrict vel,
                const double* __restrict spin, double dt, double* __restrict force,
                double* __restrict torque, double* __restrict f4, double* __restrict t4,
                bool prefetch) {
    using Batch = ParallelBond::Batch;
    const int n = static_cast<int>(B.size());
    const std::int64_t* __restrict ia3 = B.a3.data();
    const std::int64_t* __restrict ib3 = B.b3.data();
    std::uint8_t* __restrict fail = B.failure.data();
    // Only a block with a failure writes its flags (below), so the flags a step before left set
    // are cleared here (rarely: after a step with failures the scene removes the bonds, which
    // clears them too).
    if (B.failure_flags_set) {
        std::fill(B.failure.begin(), B.failure.end(), std::uint8_t{0});
        B.failure_flags_set = false;
    }
#if defined(__AVX2__)
    const bool padded = f4 != nullptr;
#else
    (void)f4;
    (void)t4;
#endif
    const double shear_per_normal = B.contact_shear_per_normal, friction = B.contact_friction;
    const double peak_factor = B.peak_stress_in_shear ? 1.0 : 0.0;
    int failures = 0;
    // The software prefetch of the next block: kLinesPerRow cache lines of each field row
    // (rows start on lines: the storage is aligned and kStride doubles are whole lines).
    constexpr int kLinesPerRow = Batch::kBlock * 8 / 64;
    constexpr int kRowBytes = Batch::kStride * 8;
    constexpr int kPrefetchIterations = Batch::kFields * kLinesPerRow / 4;
    static_assert(Batch::kFields * kLinesPerRow % 4 == 0 && kPrefetchIterations <= Batch::kBlock);
    static_assert(kRowBytes % 64 == 0);
    // the last line asked for ends inside the next block (rows of kBlock doubles, kStride apart)
    static_assert((Batch::kFields - 1) * kRowBytes + kLinesPerRow * 64 <=
                  Batch::kFields * kRowBytes);
    static_assert(kLinesPerRow * 64 == Batch::kBlock * 8);
    // Four passes per block of bonds, so each loop keeps few enough values live to stay
    // in registers: (1) the balls' data and the kinematics, (2) the carry of the tangential
    // vectors, (3) the pair's linear contact, the bond law and the outputs, (4) the scatter.
    // (One loop fewer than with the contact in a pass of its own: 0.987 [0.971, 1.014] of the
    // time on a Zen 5.)
    // The block's fields and temporaries stay in L1/L2.
    constexpr int kBlock = Batch::kBlock;
    // The block's temporaries: the outputs (force on B, torques on A and B, scattered at
    // the block's end) and the kinematics of pass (1). Rows kStride apart, like the
    // fields, so that they do not compete for the same L1 sets.
    constexpr int kTemporaries = 21;
    alignas(64) double scratch[kTemporaries][Batch::kStride];
    double* __restrict ofx = scratch[0];
    double* __restrict ofy = scratch[1];
    double* __restrict ofz = scratch[2];
    double* __restrict otax = scratch[3];
    double* __restrict otay = scratch[4];
    double* __restrict otaz = scratch[5];
    double* __restrict otbx = scratch[6];
    double* __restrict otby = scratch[7];
    double* __restrict otbz = scratch[8];
    double* __restrict t_nx = scratch[9];
    double* __restrict t_ny = scratch[10];
    double* __restrict t_nz = scratch[11];
    double* __restrict t_dist = scratch[12];
    double* __restrict t_sx = scratch[13];
    double* __restrict t_sy = scratch[14];
    double* __restrict t_sz = scratch[15];
    double* __restrict t_rx = scratch[16];
    double* __restrict t_ry = scratch[17];
    double* __restrict t_rz = scratch[18];
    double* __restrict t_tw = scratch[19];
    double* __restrict t_fail = scratch[20];
    for (int base = 0; base < n; base += kBlock) {
        const int m = std::min(kBlock, n - base);
        // this block's fields, contiguous (Batch's block-major layout)
        double* const blk = B.block(static_cast<std::size_t>(base));
        double* __restrict kn = blk + Batch::kKn * Batch::kStride;
        double* __restrict ks = blk + Batch::kKs * Batch::kStride;
        double* __restrict quarter_r2 = blk + Batch::kQuarterR2 * Batch::kStride;
        double* __restrict rest = blk + Batch::kRest * Batch::kStride;
        double* __restrict hrd = blk + Batch::kHalfRadiusDifference * Batch::kStride;
        double* __restrict inv_area = blk + Batch::kInvArea * Batch::kStride;
        double* __restrict bend_stress = blk + Batch::kBendStress * Batch::kStride;
        double* __restrict tensile = blk + Batch::kTensile * Batch::kStride;
        double* __restrict cohesion = blk + Batch::kCohesion * Batch::kStride;
        double* __restrict tan_phi = blk + Batch::kTanPhi * Batch::kStride;
        double* __restrict fsx = blk + Batch::kFsx * Batch::kStride;
        double* __restrict fsy = blk + Batch::kFsy * Batch::kStride;
        double* __restrict fsz = blk + Batch::kFsz * Batch::kStride;
        double* __restrict mt = blk + Batch::kMt * Batch::kStride;
        double* __restrict mbx = blk + Batch::kMbx * Batch::kStride;
        double* __restrict mby = blk + Batch::kMby * Batch::kStride;
        double* __restrict mbz = blk + Batch::kMbz * Batch::kStride;
        double* __restrict nx = blk + Batch::kNx * Batch::kStride;
        double* __restrict ny = blk + Batch::kNy * Batch::kStride;
        double* __restrict nz = blk + Batch::kNz * Batch::kStride;
        double* __restrict ckn = blk + Batch::kCkn * Batch::kStride;
        double* __restrict csum = blk + Batch::kCsum * Batch::kStride;
        double* __restrict cfsx = blk + Batch::kCfsx * Batch::kStride;
        double* __restrict cfsy = blk + Batch::kCfsy * Batch::kStride;
        double* __restrict cfsz = blk + Batch::kCfsz * Batch::kStride;
        const Kinematics kin{t_nx, t_ny, t_nz, t_dist, t_sx, t_sy, t_sz, t_rx, t_ry, t_rz, t_tw};
        // slot j's kinematics read straight from the balls' arrays (gathers where vectorised)
        const auto kinematics_of_slot = [&](int j) {
            const std::int64_t a3 = ia3[base + j], b3 = ib3[base + j];
            kinematics(
                Vec3{pos[a3], pos[a3 + 1], pos[a3 + 2]}, Vec3{pos[b3], pos[b3 + 1], pos[b3 + 2]},
                Vec3{vel[a3], vel[a3 + 1], vel[a3 + 2]}, Vec3{vel[b3], vel[b3 + 1], vel[b3 + 2]},
                Vec3{spin[a3], spin[a3 + 1], spin[a3 + 2]},
                Vec3{spin[b3], spin[b3 + 1], spin[b3 + 2]}, hrd[j], dt, kin, j);
        };
#if defined(__AVX2__)
        const int mg = m / kGroup * kGroup;  // slots in whole groups; the rest read one by one
        for (int j = 0; j < mg; j += kGroup) {
            // six transposes on the same indices, loaded once, into rows that stay in
            // registers or the store buffer for the kinematics of the same group of slots
            const std::int64_t* const at_a = ia3 + base + j;
            const std::int64_t* const at_b = ib3 + base + j;
            alignas(64) double r[18][kGroup];
            transpose_group(pos, at_a, r[0], r[1], r[2]);
            transpose_group(pos, at_b, r[3], r[4], r[5]);
            transpose_group(vel, at_a, r[6], r[7], r[8]);
            transpose_group(vel, at_b, r[9], r[10], r[11]);
            transpose_group(spin, at_a, r[12], r[13], r[14]);
            transpose_group(spin, at_b, r[15], r[16], r[17]);
#pragma GCC ivdep
            for (int i = 0; i < kGroup; ++i)
                kinematics(Vec3{r[0][i], r[1][i], r[2][i]}, Vec3{r[3][i], r[4][i], r[5][i]},
                           Vec3{r[6][i], r[7][i], r[8][i]}, Vec3{r[9][i], r[10][i], r[11][i]},
                           Vec3{r[12][i], r[13][i], r[14][i]}, Vec3{r[15][i], r[16][i], r[17][i]},
                           hrd[j + i], dt, kin, j + i);
        }
        for (int j = mg; j < m; ++j) {
            kinematics_of_slot(j);
        }
#else
#pragma GCC ivdep
        for (int j = 0; j < m; ++j) {
            kinematics_of_slot(j);
        }
#endif
        // (2) the bond's and its contact's tangential vectors (shear force, bending moment,
        // contact shear force) carried into the new contact plane by one shared rotation
#pragma GCC ivdep
        for (int j = 0; j < m; ++j) {
            const Vec3 nrm{t_nx[j], t_ny[j], t_nz[j]};
            const CarryRotation r(Vec3{nx[j], ny[j], nz[j]}, nrm, t_tw[j]);
            const Vec3 fs = r.apply(Vec3{fsx[j], fsy[j], fsz[j]}, nrm);
            const Vec3 mb = r.apply(Vec3{mbx[j], mby[j], mbz[j]}, nrm);
            const Vec3 cfs = r.apply(Vec3{cfsx[j], cfsy[j], cfsz[j]}, nrm);
            fsx[j] = fs.x;
            fsy[j] = fs.y;
            fsz[j] = fs.z;
            mbx[j] = mb.x;
            mby[j] = mb.y;
            mbz[j] = mb.z;
            cfsx[j] = cfs.x;
            cfsy[j] = cfs.y;
            cfsz[j] = cfs.z;
            nx[j] = nrm.x;
            ny[j] = nrm.y;
            nz[j] = nrm.z;
        }
        // (3) the pair's linear contact (compression only), on the same kinematics (it also
        // acts in the step its bond fails), then the bond law; the outputs sum the two
#pragma GCC ivdep
        for (int j = 0; j < m; ++j) {
            const Vec3 nrm{t_nx[j], t_ny[j], t_nz[j]};
            const Vec3 shear_increment{t_sx[j], t_sy[j], t_sz[j]},
                rotation_increment{t_rx[j], t_ry[j], t_rz[j]};
            Vec3 fs{fsx[j], fsy[j], fsz[j]}, mb{mbx[j], mby[j], mbz[j]};  // carried in pass (2)
            Vec3 cfs{cfsx[j], cfsy[j], cfsz[j]};                          // carried in pass (2)
            double slide;
            // was_touching = 1: the stored shear force is already zero if the pair did not touch
            const double fc =
                LinearContact::apply(ckn[j], ckn[j] * shear_per_normal, friction,
                                     csum[j] - t_dist[j], 1.0, shear_increment, cfs, slide);
            cfsx[j] = cfs.x;
            cfsy[j] = cfs.y;
            cfsz[j] = cfs.z;
            const double f_normal = kn[j] * (t_dist[j] - rest[j]);
            fs -= shear_increment * ks[j];
            const double twist_increment = dot(rotation_increment, nrm);
            const double m_twist =
                mt[j] - ks[j] * (2.0 * quarter_r2[j]) * twist_increment;                   // k_s J
            mb -= (rotation_increment - nrm * twist_increment) * (kn[j] * quarter_r2[j]);  // k_n I
            // docs/model.md 2 stresses and failure
            const double sigma_average = f_normal * inv_area[j];
            const double sigma_bending = bend_stress[j] * std::sqrt(dot(mb, mb));
            const double sigma = sigma_average + sigma_bending;
            const double tau =
                std::sqrt(dot(fs, fs)) * inv_area[j] + 0.5 * bend_stress[j] * std::abs(m_twist);
            // the normal stress of the shear strength: the average, or the peak. A 0/1 factor
            // rather than a select on the flag: GCC finds no vector type for a bool in the loop
            // and leaves the whole law scalar. Exact either way: x + 1 * y is the sum sigma,
            // x + 0 * y is x.
            const double sigma_shear = sigma_average + peak_factor * sigma_bending;
            // (arithmetic rather than || so that the loop stays branch-free and vectorises)
            const double tension = sigma > tensile[j] ? 1.0 : 0.0;
            const double shear =
                (1.0 - tension) * (tau > cohesion[j] - sigma_shear * tan_phi[j] ? 1.0 : 0.0);
            // The failure code goes to a double row, counted in the integer loop below and
            // narrowed in the scalar scatter: a byte store here would make GCC vectorise the
            // whole loop 32 slots wide, eight registers per value, and spill most of them; a
            // double sum here would be kept in order, lane by lane.
            t_fail[j] = tension + 2.0 * shear;
            const double bond_on = 1.0 - tension - shear;  // a failed bond applies no force
            fsx[j] = fs.x;
            fsy[j] = fs.y;
            fsz[j] = fs.z;
            mt[j] = m_twist;
            mbx[j] = mb.x;
            mby[j] = mb.y;
            mbz[j] = mb.z;
            // on B: tangential T = bond shear + contact shear, normal (F_c - F_n) n
            const Vec3 tangential = fs * bond_on + cfs;
            const Vec3 fb = tangential + nrm * (fc - f_normal * bond_on);
            const Vec3 moment = (mb + nrm * m_twist) * bond_on;  // on B
            const Vec3 n_cross_t = cross(nrm, tangential);
            const double la = 0.5 * t_dist[j] + hrd[j],
                         lb = 0.5 * t_dist[j] - hrd[j];  // arms, as in pass (1)
            const Vec3 tb = moment - n_cross_t * lb;     // + (-lb n) x T
            const Vec3 ta = -moment - n_cross_t * la;    // - (la n) x T
            ofx[j] = fb.x;
            ofy[j] = fb.y;
            ofz[j] = fb.z;
            otax[j] = ta.x;
            otay[j] = ta.y;
            otaz[j] = ta.z;
            otbx[j] = tb.x;
            otby[j] = tb.y;
            otbz[j] = tb.z;
        }
        std::int64_t block_failures = 0;  // integers: the sum may be vectorised
        for (int j = 0; j < m; ++j) block_failures += t_fail[j] != 0.0 ? 1 : 0;
        failures += static_cast<int>(block_failures);
        if (block_failures > 0) {  // rare: most steps break no bond, and then no flag is written
            for (int j = 0; j < m; ++j) fail[base + j] = static_cast<std::uint8_t>(t_fail[j]);
            B.failure_flags_set = true;
        }
        // (4) the scatter (not auto-vectorisable: balls repeat). Carving lists each bond under its
        // smaller ball, so runs of slots share ball a: its sums stay in registers for the
        // run instead of a load-add-store chain through memory per slot.
        // With prefetch, the first iterations ask for the next block's rows, four cache lines
        // each, so they arrive while this block and the passes of the next run (as writes, the
        // one kind keeping the loop short: 13 of the 25 rows are written back). Spread over the
        // loop rather than in one burst, they do not fill the core's queue of outstanding misses at
        // once.
        const char* const next_block =
            reinterpret_cast<const char*>(blk + Batch::kFields * Batch::kStride);
        const int prefetch_iterations = prefetch && base + kBlock < n ? kPrefetchIterations : 0;
        const auto prefetch_lines = [&](int j) {
            for (int q = 0; q < 4; ++q) {
                const int line = 4 * j + q;
                __builtin_prefetch(
                    next_block + (line / kLinesPerRow) * kRowBytes + (line % kLinesPerRow) * 64, 1);
            }
        };
#if defined(__AVX2__)
        if (padded) {
            // Each slot's three outputs as one 256-bit record (x, y, z, 0) into the padded sums:
            // two adds per slot on ball b and two per run on ball a, instead of six and six.
            // The same additions in the same order, lane by lane, so the same sums.
            const int* __restrict ball_a = B.a.data() + base;
            const int* __restrict ball_b = B.b.data() + base;
            std::int64_t run4 = 4 * static_cast<std::int64_t>(ball_a[0]);
            __m256d run_f = _mm256_setzero_pd(), run_t = _mm256_setzero_pd();
            const auto add_to = [](double* at, __m256d v) {
                _mm256_store_pd(at, _mm256_add_pd(_mm256_load_pd(at), v));
            };
            const auto scatter_record = [&](int j, __m256d fb, __m256d ta, __m256d tb) {
                const std::int64_t a4 = 4 * static_cast<std::int64_t>(ball_a[j]);
                if (a4 != run4) {
                    add_to(f4 + run4, run_f);
                    add_to(t4 + run4, run_t);
                    run4 = a4;
                    run_f = run_t = _mm256_setzero_pd();
                }
                run_f = _mm256_sub_pd(run_f, fb);
                run_t = _mm256_add_pd(run_t, ta);
                const std::int64_t b4 = 4 * static_cast<std::int64_t>(ball_b[j]);
                add_to(f4 + b4, fb);
                add_to(t4 + b4, tb);
            };
            for (int j = 0; j < mg; j += kGroup) {
                for (int i = 0; i < kGroup && j + i < prefetch_iterations; ++i)
                    prefetch_lines(j + i);
                __m256d fb[kGroup], ta[kGroup], tb[kGroup];
                records_group(ofx + j, ofy + j, ofz + j, fb);
                records_group(otax + j, otay + j, otaz + j, ta);
                records_group(otbx + j, otby + j, otbz + j, tb);
                for (int i = 0; i < kGroup; ++i) scatter_record(j + i, fb[i], ta[i], tb[i]);
            }
            for (int j = mg; j < m; ++j) {
                if (j < prefetch_iterations) prefetch_lines(j);
                scatter_record(j, _mm256_setr_pd(ofx[j], ofy[j], ofz[j], 0.0),
                               _mm256_setr_pd(otax[j], otay[j], otaz[j], 0.0),
                               _mm256_setr_pd(otbx[j], otby[j], otbz[j], 0.0));
            }
            add_to(f4 + run4, run_f);
            add_to(t4 + run4, run_t);
            continue;
        }
#endif
        std::int64_t run_a = ia3[base];
        double sfx = 0, sfy = 0, sfz = 0, stx = 0, sty = 0, stz = 0;
        for (int j = 0; j < m; ++j) {
            const std::int64_t a3 = ia3[base + j], b3 = ib3[base + j];
            if (j < prefetch_iterations) prefetch_lines(j);
            if (a3 != run_a) {
                force[run_a] += sfx;
                force[run_a + 1] += sfy;
                force[run_a + 2] += sfz;
                torque[run_a] += stx;
                torque[run_a + 1] += sty;
                torque[run_a + 2] += stz;
                run_a = a3;
                sfx = sfy = sfz = stx = sty = stz = 0;
            }
            sfx -= ofx[j];
            sfy -= ofy[j];
            sfz -= ofz[j];
            stx += otax[j];
            sty += otay[j];
            stz += otaz[j];
            force[b3] += ofx[j];
            force[b3 + 1] += ofy[j];
            force[b3 + 2] += ofz[j];
            torque[b3] += otbx[j];
            torque[b3 + 1] += otby[j];
            torque[b3 + 2] += otbz[j];
        }
        force[run_a] += sfx;
        force[run_a + 1] += sfy;
        force[run_a + 2] += sfz;
        torque[run_a] += stx;
        torque[run_a + 1] += sty;
        torque[run_a + 2] += stz;
    }
    return failures;
}

}  // namespace

int ParallelBond::update_all(Batch& B, const double* pos, const double* vel, const double* spin,
                             double dt, double* force, double* torque, bool prefetch) {
    if (B.size() == 0) return 0;
    if (!kPaddedSums || !B.padded_scatter)
        return step_kernel(B, pos, vel, spin, dt, force, torque, nullptr, nullptr, prefetch);
    // into the batch's own padded sums for the balls it reaches (0 to ball_count - 1), started
    // from the balls' arrays and copied back
    const std::int64_t balls = B.ball_count;
    B.force4.resize(static_cast<std::size_t>(4 * balls));
    B.torque4.resize(static_cast<std::size_t>(4 * balls));
    pad_xyz(force, B.force4.data(), balls);
    pad_xyz(torque, B.torque4.data(), balls);
    const int failures = step_kernel(B, pos, vel, spin, dt, force, torque, B.force4.data(),
                                     B.torque4.data(), prefetch);
    unpad_xyz(B.force4.data(), force, balls);
    unpad_xyz(B.torque4.data(), torque, balls);
    return failures;
}

int ParallelBond::update_all_padded(Batch& B, const double* pos, const double* vel,
                                    const double* spin, double dt, double* force4, double* torque4,
                                    bool prefetch) {
    if (!kPaddedSums)
        throw std::logic_error("ParallelBond::update_all_padded: this build has no padded sums");
    if (B.size() == 0) return 0;
    return step_kernel(B, pos, vel, spin, dt, nullptr, nullptr, force4, torque4, prefetch);
}

namespace {

// The parallel bond behind the plug-in interface: the Batch kernel for the step, the scalar
// Params (by bond id) for the queries.
class ParallelBondLaw final : public BondLaw {
    using Params = ParallelBond::Params;
    using State = ParallelBond::State;
    using Batch = ParallelBond::Batch;

  public:
    explicit ParallelBondLaw(const ParallelBond::Settings& settings) : settings_(settings) {}

    void add(int id, int a, int b, double ra, double rb, double rest_distance_m, const Vec3& normal,
             const BondSpec& s, const LinearContact::Params& contact) override {
        const Params p = ParallelBond::make(
            ra, rb, rest_distance_m, s.modulus_pa, s.stiffness_ratio, s.radius_multiplier,
            s.moment_factor, s.tensile_strength_pa, s.cohesion_pa, s.friction_angle_rad, settings_);
        State st;
        st.normal = normal;
        batch_.push(a, b, id, ra, rb, p, st, contact);
        if (params_.size() <= static_cast<std::size_t>(id)) params_.resize(id + 1);
        params_[id] = p;
        slot_stiffness_.push_back({ParallelBond::stiffness(p), p.shear_stiffness_n_per_m});
        slot_bending_.push_back(p.bending_stiffness_nm_per_rad);
        slot_twist_.push_back(p.twist_stiffness_nm_per_rad);
    }
    std::size_t size() const override { return batch_.size(); }
    const int* balls_a() const override { return batch_.a.data(); }
    const int* balls_b() const override { return batch_.b.data(); }
    const int* ids() const override { return batch_.id.data(); }
    int update_all(const double* pos, const double* vel, const double* spin, double dt,
                   double* force, double* torque) override {
        return with_prefetch_choice([&](bool prefetch) {
            return ParallelBond::update_all(batch_, pos, vel, spin, dt, force, torque, prefetch);
        });
    }
    bool adds_padded() const override { return kPaddedSums && batch_.padded_scatter; }
    void set_padded_sums(bool on) override { batch_.padded_scatter = on; }
    int update_all_padded(const double* pos, const double* vel, const double* spin, double dt,
                          double* force4, double* torque4) override {
        return with_prefetch_choice([&](bool prefetch) {
            return ParallelBond::update_all_padded(batch_, pos, vel, spin, dt, force4, torque4,
                                                   prefetch);
        });
    }
    void set_prefetch(BondPrefetch mode) override { prefetch_ = mode; }
    const std::uint8_t* failures() const override { return batch_.failure.data(); }
    void remove_failed() override {
        std::size_t w = batch_.first_failed();  // the slots before it stay
        for (std::size_t r = w; r < batch_.size(); ++r)
            if (!batch_.failure[r]) {
                slot_stiffness_[w] = slot_stiffness_[r];
                slot_bending_[w] = slot_bending_[r];
                slot_twist_[w] = slot_twist_[r];
                ++w;
            }
        slot_stiffness_.resize(w);
        slot_bending_.resize(w);
        slot_twist_.resize(w);
        batch_.remove_failed();
    }
    BondState state(std::size_t slot, double distance_m) const override {
        return batch_.state(slot, distance_m);
    }
    BondConstants constants(int id) const override {
        const Params& p = params_.at(id);
        return {p.normal_stiffness_n_per_m,
                p.shear_stiffness_n_per_m,
                p.bending_stiffness_nm_per_rad,
                p.twist_stiffness_nm_per_rad,
                p.rest_distance_m,
                p.radius_m,
                p.area_m2,
                p.tensile_strength_pa,
                p.cohesion_pa,
                p.tan_friction};
    }
    double add_strain_energy(const std::vector<Vec3>& position, double sum) const override {
        // Each slot's energy in a vectorised loop over a block (the divisions eight at a time),
        // then added in slot order.
        const double* __restrict pos = &position[0].x;
        const double shear_per_normal = batch_.contact_shear_per_normal;
        alignas(64) double energy[Batch::kBlock];
        const auto n = static_cast<int>(batch_.size());
        for (int base = 0; base < n; base += Batch::kBlock) {
            const int m = std::min(Batch::kBlock, n - base);
            const double* const blk =
                batch_.data.data() + (base / Batch::kBlock) * (Batch::kFields * Batch::kStride);
            const auto row = [blk](int f) { return blk + f * Batch::kStride; };
            const double* __restrict kn = row(Batch::kKn);
            const double* __restrict ks = row(Batch::kKs);
            const double* __restrict rest = row(Batch::kRest);
            const double* __restrict fsx = row(Batch::kFsx);
            const double* __restrict fsy = row(Batch::kFsy);
            const double* __restrict fsz = row(Batch::kFsz);
            const double* __restrict mt = row(Batch::kMt);
            const double* __restrict mbx = row(Batch::kMbx);
            const double* __restrict mby = row(Batch::kMby);
            const double* __restrict mbz = row(Batch::kMbz);
            const double* __restrict ckn = row(Batch::kCkn);
            const double* __restrict csum = row(Batch::kCsum);
            const double* __restrict cfsx = row(Batch::kCfsx);
            const double* __restrict cfsy = row(Batch::kCfsy);
            const double* __restrict cfsz = row(Batch::kCfsz);
            const std::int64_t* __restrict a3 = batch_.a3.data() + base;
            const std::int64_t* __restrict b3 = batch_.b3.data() + base;
            const double* __restrict kb = slot_bending_.data() + base;
            const double* __restrict kt = slot_twist_.data() + base;
#pragma GCC ivdep
            for (int j = 0; j < m; ++j) {
                const Vec3 d{pos[b3[j]] - pos[a3[j]], pos[b3[j] + 1] - pos[a3[j] + 1],
                             pos[b3[j] + 2] - pos[a3[j] + 2]};
                const double distance_m = norm(d);
                const double bond = ParallelBond::strain_energy(
                    kn[j], ks[j], kt[j], kb[j], kn[j] * (distance_m - rest[j]),
                    Vec3{fsx[j], fsy[j], fsz[j]}, mt[j], Vec3{mbx[j], mby[j], mbz[j]});
                const double overlap = csum[j] - distance_m;  // its linear contact
                const double contact =
                    LinearContact::strain_energy({ckn[j], ckn[j] * shear_per_normal, 0.0}, overlap,
                                                 Vec3{cfsx[j], cfsy[j], cfsz[j]});
                energy[j] = overlap > 0 ? bond + contact : bond;
            }
            for (int j = 0; j < m; ++j) sum += energy[j];
        }
        return sum;
    }
    void add_stiffness(const std::vector<Vec3>& position, const std::vector<double>& radius,
                       std::vector<double>& kt, std::vector<double>& kr) const override {
        for (std::size_t slot = 0; slot < batch_.size(); ++slot) {
            const auto& [s, shear_n_per_m] = slot_stiffness_[slot];
            const int a = batch_.a[slot], b = batch_.b[slot];
            const double sum = batch_.sum_of_radii(slot);
            const bool touching = norm2(position[b] - position[a]) < sum * sum;
            const auto c = LinearContact::stiffness(batch_.contact_params(slot));
            for (int i : {a, b}) {
                kt[i] += s.translational_n_per_m;
                // the shear spring at the contact point (arm ~ R) also resists rotation
                kr[i] += s.rotational_nm_per_rad + shear_n_per_m * radius[i] * radius[i];
                if (touching) {  // its linear contact, in parallel
                    kt[i] += c.normal_n_per_m + c.shear_n_per_m;
                    kr[i] += c.shear_n_per_m * radius[i] * radius[i];
                }
            }
        }
    }
    LinearContact::Params contact_params(std::size_t slot) const override {
        return batch_.contact_params(slot);
    }
    Vec3 contact_shear_force(std::size_t slot) const override {
        return batch_.contact_shear_force(slot);
    }
    double half_radius_difference(std::size_t slot) const override {
        return batch_.half_radius_difference(slot);
    }

  private:
    // One step by `step(prefetch)`, prefetching as set, or as the timed choice says.
    template <class Step>
    int with_prefetch_choice(const Step& step) {
        if (prefetch_ != BondPrefetch::automatic) return step(prefetch_ == BondPrefetch::on);
        const bool prefetch = choice_.next();
        if (!choice_.trial()) {
            choice_.took(0);
            return step(prefetch);
        }
        const auto start = std::chrono::steady_clock::now();
        const int failed = step(prefetch);
        choice_.took(
            std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
        return failed;
    }

    ParallelBond::Settings settings_;
    BondPrefetch prefetch_ = BondPrefetch::automatic;
    PrefetchChoice choice_;
    Batch batch_;
    std::vector<Params> params_;  // by bond id
    // by slot, for the time step: the bond's stiffnesses and its k_s A (the shear spring's
    // resistance to rotation at the contact point)
    struct SlotStiffness {
        ParallelBond::Stiffness bond;
        double shear_n_per_m;
    };
    std::vector<SlotStiffness> slot_stiffness_;
    std::vector<double> slot_bending_, slot_twist_;  // by slot, for the strain energy: k_n I, k_s J
};

}  // namespace

const std::vector<LawSetting>& parallel_bond_settings() {
    static const std::vector<LawSetting> table{
        {"shear_normal_stress",
         "-",
         "normal stress sigma_s in the shear strength c - sigma_s tan(phi): average, F_n/A over "
         "the cross-section (PFC's linear parallel bond); peak, with the bending term beta |M_b| "
         "R/I (docs/model.md 2)",
         {"average", "peak"}},
        {"stiffness_length",
         "-",
         "L in the bond stiffness k_n = E/L: radii_sum, R_A + R_B (PFC's deformability); "
         "distance, the centre distance when the bond formed (docs/model.md 2)",
         {"radii_sum", "distance"}},
    };
    return table;
}

ParallelBondSettings ParallelBondSettings::from(const LawSettings& values) {
    const auto& declared = parallel_bond_settings();
    ParallelBondSettings s;
    s.shear_normal_stress = static_cast<ShearNormalStress>(
        static_cast<int>(law_setting(declared, values, "shear_normal_stress")));
    s.stiffness_length = static_cast<StiffnessLength>(
        static_cast<int>(law_setting(declared, values, "stiffness_length")));
    return s;
}

std::unique_ptr<BondLaw> make_parallel_bond_law(const LawSettings& settings) {
    return std::make_unique<ParallelBondLaw>(ParallelBond::Settings::from(settings));
}

}  // namespace rftdem::dem
