#pragma once
// Small 3-vector used by the DEM kernels. Per-ball data is stored as one
// contiguous array per quantity (std::vector<Vec3> positions, velocities, ...),
// LAMMPS-style, so every kernel is a plain loop over flat memory.
#include <cmath>

namespace rftdem::dem {

struct Vec3 {
    double x = 0, y = 0, z = 0;
    Vec3& operator+=(const Vec3& o) {
        x += o.x;
        y += o.y;
        z += o.z;
        return *this;
    }
    Vec3& operator-=(const Vec3& o) {
        x -= o.x;
        y -= o.y;
        z -= o.z;
        return *this;
    }
    Vec3& operator*=(double s) {
        x *= s;
        y *= s;
        z *= s;
        return *this;
    }
};

inline Vec3 operator+(Vec3 a, const Vec3& b) { return a += b; }
inline Vec3 operator-(Vec3 a, const Vec3& b) { return a -= b; }
inline Vec3 operator-(const Vec3& a) { return {-a.x, -a.y, -a.z}; }
inline Vec3 operator*(Vec3 a, double s) { return a *= s; }
inline Vec3 operator*(double s, Vec3 a) { return a *= s; }
inline double dot(const Vec3& a, const Vec3& b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
inline Vec3 cross(const Vec3& a, const Vec3& b) {
    return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
inline double norm2(const Vec3& a) { return dot(a, a); }
inline double norm(const Vec3& a) { return std::sqrt(dot(a, a)); }

// Carries tangential vectors of one contact (shear force, bending moment) from the
// contact plane with normal n_old into the plane with normal n_new, as PFC's objective
// incremental update does: the minimal rotation n_old -> n_new (Rodrigues in the
// trig-free form R v = c v + w x v + w (w.v)/(1+c), w = n_old x n_new, c = n_old.n_new,
// exact), followed by the spin of the pair about n_new by twist_rad (Cayley form: an
// exact rotation by 2 atan(twist/2), equal to twist to O(twist^3)). Both are
// orthogonal, so the magnitude is preserved; a rigid rotation of the pair rotates v
// with it. The coefficients are computed once per contact and shared by the vectors it
// carries (one division for both 1/(1+c) and 1/(1+h^2)).
struct CarryRotation {
    Vec3 w;
    double c, k, a, b;
    CarryRotation(const Vec3& n_old, const Vec3& n_new, double twist_rad) {
        c = dot(n_old, n_new);
        w = cross(n_old, n_new);
        const double h = 0.5 * twist_rad, hh = 1.0 + h * h, cc = 1.0 + c;
        const double q = 1.0 / (cc * hh);
        k = q * hh;                 // 1/(1+c)
        const double inv = q * cc;  // 1/(1+h^2)
        a = (1.0 - h * h) * inv;
        b = 2.0 * h * inv;
    }
    Vec3 apply(const Vec3& x, const Vec3& n_new) const {
        const Vec3 r = x * c + cross(w, x) + w * (dot(w, x) * k);
        const Vec3 t = r * a + cross(n_new, r) * b;
        return t - n_new * dot(t, n_new);  // drop the rounding residue along the normal
    }
};

inline void carry_tangential_pair(Vec3& u, Vec3& v, const Vec3& n_old, const Vec3& n_new,
                                  double twist_rad) {
    const CarryRotation r(n_old, n_new, twist_rad);
    u = r.apply(u, n_new);
    v = r.apply(v, n_new);
}

}  // namespace rftdem::dem
