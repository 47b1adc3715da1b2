// VTK legacy output: balls with radius, velocity, coefficient; bonds with state.
#include <catch2/catch.hpp>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "dem/crush.hpp"
#include "dem/scene.hpp"
#include "dem/vtk.hpp"
#include "lattice.hpp"

using namespace rftdem::dem;

namespace {
std::string slurp(const std::filesystem::path& p) {
    std::ifstream in(p);
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
}
}  // namespace

TEST_CASE("VTK files list every ball and bond with their data", "[dem][vtk]") {
    Scene s;
    s.add_ball({0, 0, 0}, 3e-5, 2650);
    s.add_ball({6e-5, 0, 0}, 3e-5, 2650);
    s.add_ball({0, 6e-5, 0}, 3e-5, 2650);
    s.add_bond(0, 1, {});
    s.add_bond(0, 2, {});
    s.velocity[1] = {1, 2, 3};
    const auto dir = std::filesystem::temp_directory_path() / "rftdem-test-vtk";
    std::filesystem::create_directories(dir);
    write_vtk_balls(s, dir / "balls.vtk", {0.5, 1.0, 1.5});
    write_vtk_bonds(s, dir / "bonds.vtk");
    const std::string balls = slurp(dir / "balls.vtk"), bonds = slurp(dir / "bonds.vtk");
    CHECK(balls.rfind("# vtk DataFile Version 3.0", 0) == 0);
    CHECK(balls.find("POINTS 3 double") != std::string::npos);
    CHECK(balls.find("VERTICES 3 6") != std::string::npos);
    CHECK(balls.find("SCALARS radius double 1") != std::string::npos);
    CHECK(balls.find("VECTORS velocity double\n0 0 0\n1 2 3\n") != std::string::npos);
    CHECK(balls.find("SCALARS coefficient double 1\nLOOKUP_TABLE default\n0.5\n1\n1.5\n") !=
          std::string::npos);
    CHECK(bonds.find("LINES 2 6\n2 0 1\n2 0 2\n") != std::string::npos);
    CHECK(bonds.find("SCALARS state int 1\nLOOKUP_TABLE default\n0\n0\n") != std::string::npos);
    std::filesystem::remove_all(dir);
}

TEST_CASE("crush writes VTK at the requested moments and at the stop", "[dem][vtk]") {
    const Specimen sp = carve(testing::cubic_lattice(5, 3.5e-5), 0.3e-3, 0.05);
    CrushSettings cs;
    cs.plate_velocity_m_per_s = 0.5;
    cs.max_steps = 2000;
    const auto dir = std::filesystem::temp_directory_path() / "rftdem-test-vtk-crush";
    std::filesystem::remove_all(dir);
    cs.vtk_directory = dir.string();
    cs.vtk_displacement_ratios = {0.0};
    cs.vtk_at_stop = true;
    crush(sp, Material{}, BondProperties::uniform(sp.bond_count()), cs);
    CHECK(std::filesystem::exists(dir / "balls_0.vtk"));
    CHECK(std::filesystem::exists(dir / "bonds_0.vtk"));
    CHECK(std::filesystem::exists(dir / "balls_stop.vtk"));
    CHECK(std::filesystem::exists(dir / "bonds_stop.vtk"));
    std::filesystem::remove_all(dir);
}
