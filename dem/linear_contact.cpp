// The vectorised step-loop kernel of the LinearContact law (see linear_contact.hpp for the
// equations). GCC auto-vectorises the loop (AVX2/AVX-512 gathers with -march=native); `omp simd`
// would privatise the Vec3 temporaries into per-lane arrays and block it.
#include "dem/linear_contact.hpp"

#include <algorithm>

namespace rftdem::dem {

namespace {

// kRecord: the doubles a ball takes in force and torque, 3 (xyz) or 4 (padded sums).
template <int kRecord>
void step_contacts(LinearContact::Batch& B, const double* __restrict pos,
                   const double* __restrict vel, const double* __restrict spin, double dt,
                   double* __restrict force, double* __restrict torque) {
    const int n = static_cast<int>(B.size());
    const std::int64_t* __restrict ia3 = B.a3.data();
    const std::int64_t* __restrict ib3 = B.b3.data();
    const double* __restrict sum = B.sum_radii.data();
    const double* __restrict hrd = B.half_radius_difference.data();
    const double* __restrict kn = B.kn.data();
    const double* __restrict ks = B.ks.data();
    const double* __restrict mu = B.mu.data();
    double* __restrict fsx = B.fsx.data();
    double* __restrict fsy = B.fsy.data();
    double* __restrict fsz = B.fsz.data();
    double* __restrict nx = B.nx.data();
    double* __restrict ny = B.ny.data();
    double* __restrict nz = B.nz.data();
    double* __restrict touching = B.touching.data();
    std::uint8_t* __restrict sliding = B.sliding.data();
    // Two passes per block (gathers and kinematics, then the law), as in the bond kernel.
    constexpr int kBlock = 128;
    // outputs of the block (force on B, torques on A and B), scattered at the block's end
    alignas(64) double ofx[kBlock], ofy[kBlock], ofz[kBlock], otax[kBlock], otay[kBlock],
        otaz[kBlock], otbx[kBlock], otby[kBlock], otbz[kBlock];
    alignas(64) double t_nx[kBlock], t_ny[kBlock], t_nz[kBlock], t_ov[kBlock], t_la[kBlock],
        t_lb[kBlock];
    alignas(64) double t_sx[kBlock], t_sy[kBlock], t_sz[kBlock], t_tw[kBlock], t_on[kBlock],
        t_slide[kBlock];
    for (int base = 0; base < n; base += kBlock) {
        const int m = std::min(kBlock, n - base);
#pragma GCC ivdep
        for (int j = 0; j < m; ++j) {
            const int k = base + j;
            const std::int64_t a3 = ia3[k], b3 = ib3[k];
            const Vec3 d{pos[b3] - pos[a3], pos[b3 + 1] - pos[a3 + 1], pos[b3 + 2] - pos[a3 + 2]};
            const double d2 = dot(d, d);
            const double dist = std::sqrt(d2);
            const Vec3 nrm = d * (1.0 / dist);
            const double la = 0.5 * dist + hrd[k],
                         lb = 0.5 * dist - hrd[k];  // arms to the contact point
            const Vec3 wa{spin[a3], spin[a3 + 1], spin[a3 + 2]},
                wb{spin[b3], spin[b3 + 1], spin[b3 + 2]};
            const Vec3 va{vel[a3], vel[a3 + 1], vel[a3 + 2]}, vb{vel[b3], vel[b3 + 1], vel[b3 + 2]};
            const Vec3 vrel = vb - va - cross(wb * lb + wa * la, nrm);
            const Vec3 shear_increment = (vrel - nrm * dot(vrel, nrm)) * dt;
            t_nx[j] = nrm.x;
            t_ny[j] = nrm.y;
            t_nz[j] = nrm.z;
            t_ov[j] = sum[k] - dist;
            t_la[j] = la;
            t_lb[j] = lb;
            t_sx[j] = shear_increment.x;
            t_sy[j] = shear_increment.y;
            t_sz[j] = shear_increment.z;
            t_tw[j] = 0.5 * dot(wa + wb, nrm) * dt;
            t_on[j] = d2 < sum[k] * sum[k] ? 1.0 : 0.0;
        }
#pragma GCC ivdep
        for (int j = 0; j < m; ++j) {
            const int k = base + j;
            const Vec3 nrm{t_nx[j], t_ny[j], t_nz[j]};
            const double on = t_on[j];
            Vec3 fs = CarryRotation(Vec3{nx[k], ny[k], nz[k]}, nrm, t_tw[j])
                          .apply(Vec3{fsx[k], fsy[k], fsz[k]}, nrm);
            double slide;
            const double f_normal =
                LinearContact::apply(kn[k], ks[k], mu[k], t_ov[j], touching[k],
                                     Vec3{t_sx[j], t_sy[j], t_sz[j]}, fs, slide);
            fsx[k] = fs.x;
            fsy[k] = fs.y;
            fsz[k] = fs.z;
            nx[k] = nrm.x;
            ny[k] = nrm.y;
            nz[k] = nrm.z;
            touching[k] = on;
            t_slide[j] = slide;  // narrowed to the byte in the scalar scatter loop
            const Vec3 fb = nrm * f_normal + fs;
            const Vec3 n_cross_fs = cross(nrm, fs);
            ofx[j] = fb.x;
            ofy[j] = fb.y;
            ofz[j] = fb.z;
            const double la = t_la[j], lb = t_lb[j];
            otax[j] = -la * n_cross_fs.x;
            otay[j] = -la * n_cross_fs.y;
            otaz[j] = -la * n_cross_fs.z;
            otbx[j] = -lb * n_cross_fs.x;
            otby[j] = -lb * n_cross_fs.y;
            otbz[j] = -lb * n_cross_fs.z;
        }
        for (int j = 0; j < m; ++j) {
            const int k = base + j;
            sliding[k] = static_cast<std::uint8_t>(t_slide[j]);
            if (t_on[j] == 0.0) continue;
            const std::int64_t a3 = kRecord == 3 ? ia3[k] : kRecord * std::int64_t{B.a[k]},
                               b3 = kRecord == 3 ? ib3[k] : kRecord * std::int64_t{B.b[k]};
            force[b3] += ofx[j];
            force[b3 + 1] += ofy[j];
            force[b3 + 2] += ofz[j];
            force[a3] -= ofx[j];
            force[a3 + 1] -= ofy[j];
            force[a3 + 2] -= ofz[j];
            torque[a3] += otax[j];
            torque[a3 + 1] += otay[j];
            torque[a3 + 2] += otaz[j];
            torque[b3] += otbx[j];
            torque[b3 + 1] += otby[j];
            torque[b3 + 2] += otbz[j];
        }
    }
}

}  // namespace

void LinearContact::update_all(Batch& B, const double* pos, const double* vel, const double* spin,
                               double dt, double* force, double* torque) {
    step_contacts<3>(B, pos, vel, spin, dt, force, torque);
}

void LinearContact::update_all_padded(Batch& B, const double* pos, const double* vel,
                                      const double* spin, double dt, double* force4,
                                      double* torque4) {
    step_contacts<4>(B, pos, vel, spin, dt, force4, torque4);
}

}  // namespace rftdem::dem
