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
// incremental update does: the minimal rotation n_old -> n_new (the quaternion
// (1 + c, w), w = n_old x n_new, c = n_old.n_new: exact, trig-free), followed by the spin
// of the pair about n_new by twist_rad (the quaternion (1, h n_new), h = twist/2: an exact
// rotation by 2 atan(twist/2), equal to twist to O(twist^3)). The two are composed into
// one quaternion (s, u) = (1, h n_new)(1 + c, w), used unnormalised:
// R v = v + 2 (s u x v + u x (u x v)) / (s^2 + |u|^2), exact for any scale of (s, u).
// A rotation, so the magnitude is preserved; a rigid rotation of the pair rotates v with
// it. The coefficients are computed once per contact (one division) and shared by the
// vectors it carries; the composed form costs fewer operations per vector than the two
// rotations in turn.
struct CarryRotation {
    Vec3 u;
    double s, f;
    CarryRotation(const Vec3& n_old, const Vec3& n_new, double twist_rad) {
        const double c = dot(n_old, n_new);
        const Vec3 w = cross(n_old, n_new);
        const double h = 0.5 * twist_rad;
        s = 1.0 + c;  // the product's scalar part drops h n_new.w = 0
        u = w + n_new * (s * h) + cross(n_new, w) * h;
        f = 2.0 / (s * s + dot(u, u));
    }
    Vec3 apply(const Vec3& x, const Vec3& n_new) const {
        const Vec3 ux = cross(u, x);
        const Vec3 t = x + (ux * s + cross(u, ux)) * f;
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
