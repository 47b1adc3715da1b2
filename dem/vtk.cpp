#include "dem/vtk.hpp"

#include <fstream>
#include <stdexcept>

#include "dem/scene.hpp"

namespace rftdem::dem {

namespace {
std::ofstream open_vtk(const std::filesystem::path& path, const char* title) {
    std::ofstream out(path);
    if (!out) throw std::runtime_error("cannot write VTK file " + path.string());
    out.precision(9);
    out << "# vtk DataFile Version 3.0\n" << title << "\nASCII\nDATASET POLYDATA\n";
    return out;
}
void write_points(std::ofstream& out, const Scene& s) {
    out << "POINTS " << s.ball_count() << " double\n";
    for (const Vec3& p : s.position) out << p.x << ' ' << p.y << ' ' << p.z << '\n';
}
}  // namespace

void write_vtk_balls(const Scene& s, const std::filesystem::path& path,
                     const std::vector<double>& coefficient) {
    auto out = open_vtk(path, "rftdem balls");
    write_points(out, s);
    const std::size_t n = s.ball_count();
    out << "VERTICES " << n << ' ' << 2 * n << '\n';
    for (std::size_t i = 0; i < n; ++i) out << "1 " << i << '\n';
    out << "POINT_DATA " << n << "\nSCALARS radius double 1\nLOOKUP_TABLE default\n";
    for (double r : s.radius) out << r << '\n';
    out << "VECTORS velocity double\n";
    for (const Vec3& v : s.velocity) out << v.x << ' ' << v.y << ' ' << v.z << '\n';
    out << "VECTORS spin double\n";
    for (const Vec3& w : s.spin) out << w.x << ' ' << w.y << ' ' << w.z << '\n';
    if (coefficient.size() == n) {
        out << "SCALARS coefficient double 1\nLOOKUP_TABLE default\n";
        for (double c : coefficient) out << c << '\n';
    }
}

void write_vtk_bonds(const Scene& s, const std::filesystem::path& path) {
    auto out = open_vtk(path, "rftdem bonds");
    write_points(out, s);
    const std::size_t m = s.bond_count();
    out << "LINES " << m << ' ' << 3 * m << '\n';
    for (std::size_t k = 0; k < m; ++k)
        out << "2 " << s.bond_ball_a(k) << ' ' << s.bond_ball_b(k) << '\n';
    std::vector<int> state(m, 0);
    for (const BondEvent& e : s.breaks) state[e.bond] = e.tension ? 1 : 2;
    out << "CELL_DATA " << m << "\nSCALARS state int 1\nLOOKUP_TABLE default\n";
    for (int v : state) out << v << '\n';
    out << "SCALARS normal_force_n double 1\nLOOKUP_TABLE default\n";
    for (std::size_t k = 0; k < m; ++k)
        out << (s.bond_intact(k) ? s.bond_state(k).normal_force_n : 0.0) << '\n';
}

}  // namespace rftdem::dem
