// The vectorised step-loop kernel of the ParallelBond law (see parallel_bond.hpp for the equations).
// GCC auto-vectorises the loop (AVX2/AVX-512 gathers with -march=native); `omp simd`
// would privatise the Vec3 temporaries into per-lane arrays and block it.
#include "dem/parallel_bond.hpp"

#include <algorithm>

namespace rftdem::dem {

int ParallelBond::update_all(Batch& B, const double* __restrict pos, const double* __restrict vel,
                      const double* __restrict spin, double dt, double* __restrict force,
                              double* __restrict torque) {
  const int n = static_cast<int>(B.size());
  const std::int64_t* __restrict ia3 = B.a3.data();
  const std::int64_t* __restrict ib3 = B.b3.data();
  double* __restrict fsx = B.fsx.data(); double* __restrict fsy = B.fsy.data(); double* __restrict fsz = B.fsz.data();
  double* __restrict mt = B.mt.data();
  double* __restrict mbx = B.mbx.data(); double* __restrict mby = B.mby.data(); double* __restrict mbz = B.mbz.data();
  double* __restrict nx = B.nx.data(); double* __restrict ny = B.ny.data(); double* __restrict nz = B.nz.data();
  std::uint8_t* __restrict fail = B.failure.data();
  const double* __restrict kn = B.kn.data(); const double* __restrict ks = B.ks.data();
  const double* __restrict quarter_r2 = B.quarter_r2.data();
  const double* __restrict rest = B.rest.data(); const double* __restrict hrd = B.half_radius_difference.data();
  const double* __restrict inv_area = B.inv_area.data(); const double* __restrict bend_stress = B.bend_stress.data();
  const double* __restrict tensile = B.tensile.data();
  const double* __restrict cohesion = B.cohesion.data(); const double* __restrict tan_phi = B.tan_phi.data();
  const double* __restrict ckn = B.ckn.data(); const double* __restrict csum = B.csum.data();
  const double shear_per_normal = B.contact_shear_per_normal, friction = B.contact_friction;
  double* __restrict cfsx = B.cfsx.data(); double* __restrict cfsy = B.cfsy.data(); double* __restrict cfsz = B.cfsz.data();
  int failures = 0;
  // Three passes per block of bonds, so each loop keeps few enough values live to stay
  // in registers: (1) gathers and kinematics, (2) the bond law, (3) the linear contact. The block's temporaries
  // (13 x 128 doubles) stay in L1.
  constexpr int kBlock = 128;
  // outputs of the block (force on B, torques on A and B), scattered at the block's end
  alignas(64) double ofx[kBlock], ofy[kBlock], ofz[kBlock], otax[kBlock], otay[kBlock], otaz[kBlock], otbx[kBlock],
      otby[kBlock], otbz[kBlock];
  alignas(64) double t_nx[kBlock], t_ny[kBlock], t_nz[kBlock], t_dist[kBlock];
  alignas(64) double t_sx[kBlock], t_sy[kBlock], t_sz[kBlock], t_rx[kBlock], t_ry[kBlock], t_rz[kBlock], t_tw[kBlock], t_fc[kBlock];
  for (int base = 0; base < n; base += kBlock) {
    const int m = std::min(kBlock, n - base);
#pragma GCC ivdep
    for (int j = 0; j < m; ++j) {
      const int k = base + j;
      const std::int64_t a3 = ia3[k], b3 = ib3[k];
      const Vec3 d{pos[b3] - pos[a3], pos[b3 + 1] - pos[a3 + 1], pos[b3 + 2] - pos[a3 + 2]};
      const double dist = std::sqrt(dot(d, d));
      const Vec3 nrm = d * (1.0 / dist);
      // contact point in the middle of the gap: arms la n from A and -lb n from B
      const double la = 0.5 * dist + hrd[k], lb = 0.5 * dist - hrd[k];
      const Vec3 wa{spin[a3], spin[a3 + 1], spin[a3 + 2]}, wb{spin[b3], spin[b3 + 1], spin[b3 + 2]};
      const Vec3 va{vel[a3], vel[a3 + 1], vel[a3 + 2]}, vb{vel[b3], vel[b3 + 1], vel[b3 + 2]};
      // v_B + w_B x (-lb n) - v_A - w_A x (la n)
      const Vec3 vrel = vb - va - cross(wb * lb + wa * la, nrm);
      const Vec3 shear_increment = (vrel - nrm * dot(vrel, nrm)) * dt;
      const Vec3 rotation_increment = (wb - wa) * dt;
      t_nx[j] = nrm.x; t_ny[j] = nrm.y; t_nz[j] = nrm.z;
      t_dist[j] = dist;
      t_sx[j] = shear_increment.x; t_sy[j] = shear_increment.y; t_sz[j] = shear_increment.z;
      t_rx[j] = rotation_increment.x; t_ry[j] = rotation_increment.y; t_rz[j] = rotation_increment.z;
      t_tw[j] = 0.5 * dot(wa + wb, nrm) * dt;
    }
    // (2) the bond's and its contact's tangential vectors (shear force, bending moment,
    // contact shear force) carried into the new contact plane by one shared rotation
#pragma GCC ivdep
    for (int j = 0; j < m; ++j) {
      const int k = base + j;
      const Vec3 nrm{t_nx[j], t_ny[j], t_nz[j]};
      const CarryRotation r(Vec3{nx[k], ny[k], nz[k]}, nrm, t_tw[j]);
      const Vec3 fs = r.apply(Vec3{fsx[k], fsy[k], fsz[k]}, nrm);
      const Vec3 mb = r.apply(Vec3{mbx[k], mby[k], mbz[k]}, nrm);
      const Vec3 cfs = r.apply(Vec3{cfsx[k], cfsy[k], cfsz[k]}, nrm);
      fsx[k] = fs.x; fsy[k] = fs.y; fsz[k] = fs.z;
      mbx[k] = mb.x; mby[k] = mb.y; mbz[k] = mb.z;
      cfsx[k] = cfs.x; cfsy[k] = cfs.y; cfsz[k] = cfs.z;
      nx[k] = nrm.x; ny[k] = nrm.y; nz[k] = nrm.z;
    }
    // (3) the pair's linear contact (compression only), on the same kinematics; it
    // also acts in the step its bond fails. Its shear force goes back to the state, its
    // normal force to t_fc; pass (4) adds both to the bond's.
#pragma GCC ivdep
    for (int j = 0; j < m; ++j) {
      const int k = base + j;
      Vec3 cfs{cfsx[k], cfsy[k], cfsz[k]};  // carried in pass (2)
      bool slide;
      // was_touching = 1: the stored shear force is already zero if the pair did not touch
      t_fc[j] = LinearContact::apply(ckn[k], ckn[k] * shear_per_normal, friction, csum[k] - t_dist[j], 1.0, Vec3{t_sx[j], t_sy[j], t_sz[j]},
                                     cfs, slide);
      cfsx[k] = cfs.x; cfsy[k] = cfs.y; cfsz[k] = cfs.z;
    }
    // (4) the bond law; the outputs sum the bond and its pair's contact
#pragma GCC ivdep
    for (int j = 0; j < m; ++j) {
      const int k = base + j;
      const Vec3 nrm{t_nx[j], t_ny[j], t_nz[j]};
      const Vec3 shear_increment{t_sx[j], t_sy[j], t_sz[j]}, rotation_increment{t_rx[j], t_ry[j], t_rz[j]};
      Vec3 fs{fsx[k], fsy[k], fsz[k]}, mb{mbx[k], mby[k], mbz[k]};  // carried in pass (2)
      const double f_normal = kn[k] * (t_dist[j] - rest[k]);
      fs -= shear_increment * ks[k];
      const double twist_increment = dot(rotation_increment, nrm);
      const double m_twist = mt[k] - ks[k] * (2.0 * quarter_r2[k]) * twist_increment;  // k_s J
      mb -= (rotation_increment - nrm * twist_increment) * (kn[k] * quarter_r2[k]);   // k_n I
      // MODEL.md 2 stresses and failure
      const double sigma = f_normal * inv_area[k] + bend_stress[k] * std::sqrt(dot(mb, mb));
      const double tau = std::sqrt(dot(fs, fs)) * inv_area[k] + 0.5 * bend_stress[k] * std::abs(m_twist);
      // (arithmetic rather than || so that the loop stays branch-free and vectorises)
      const double tension = sigma > tensile[k] ? 1.0 : 0.0;
      const double shear = (1.0 - tension) * (tau > cohesion[k] - sigma * tan_phi[k] ? 1.0 : 0.0);
      fail[k] = static_cast<std::uint8_t>(tension + 2.0 * shear);
      failures += static_cast<int>(tension + shear);
      const double bond_on = 1.0 - tension - shear;  // a failed bond applies no force
      fsx[k] = fs.x; fsy[k] = fs.y; fsz[k] = fs.z;
      mt[k] = m_twist;
      mbx[k] = mb.x; mby[k] = mb.y; mbz[k] = mb.z;
      // on B: tangential T = bond shear + contact shear, normal (F_c - F_n) n
      const Vec3 tangential = fs * bond_on + Vec3{cfsx[k], cfsy[k], cfsz[k]};
      const Vec3 fb = tangential + nrm * (t_fc[j] - f_normal * bond_on);
      const Vec3 moment = (mb + nrm * m_twist) * bond_on;  // on B
      const Vec3 n_cross_t = cross(nrm, tangential);
      const double la = 0.5 * t_dist[j] + hrd[k], lb = 0.5 * t_dist[j] - hrd[k];  // arms, as in pass (1)
      const Vec3 tb = moment - n_cross_t * lb;   // + (-lb n) x T
      const Vec3 ta = -moment - n_cross_t * la;  // - (la n) x T
      ofx[j] = fb.x; ofy[j] = fb.y; ofz[j] = fb.z;
      otax[j] = ta.x; otay[j] = ta.y; otaz[j] = ta.z;
      otbx[j] = tb.x; otby[j] = tb.y; otbz[j] = tb.z;
    }
    // scatter (not vectorisable: balls repeat). Carving lists each bond under its
    // smaller ball, so runs of slots share ball a: its sums stay in registers for the
    // run instead of a load-add-store chain through memory per slot.
    std::int64_t run_a = ia3[base];
    double sfx = 0, sfy = 0, sfz = 0, stx = 0, sty = 0, stz = 0;
    for (int j = 0; j < m; ++j) {
      const int k = base + j;
      const std::int64_t a3 = ia3[k], b3 = ib3[k];
      if (a3 != run_a) {
        force[run_a] += sfx; force[run_a + 1] += sfy; force[run_a + 2] += sfz;
        torque[run_a] += stx; torque[run_a + 1] += sty; torque[run_a + 2] += stz;
        run_a = a3;
        sfx = sfy = sfz = stx = sty = stz = 0;
      }
      sfx -= ofx[j]; sfy -= ofy[j]; sfz -= ofz[j];
      stx += otax[j]; sty += otay[j]; stz += otaz[j];
      force[b3] += ofx[j]; force[b3 + 1] += ofy[j]; force[b3 + 2] += ofz[j];
      torque[b3] += otbx[j]; torque[b3 + 1] += otby[j]; torque[b3 + 2] += otbz[j];
    }
    force[run_a] += sfx; force[run_a + 1] += sfy; force[run_a + 2] += sfz;
    torque[run_a] += stx; torque[run_a + 1] += sty; torque[run_a + 2] += stz;
  }
  return failures;
}

}  // namespace rftdem::dem
