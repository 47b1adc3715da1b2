#pragma once
// ParaView output: VTK XML PolyData (.vtp, binary, zlib-compressed, appended raw data) and a
// .pvd collection that makes the moments of one crush a time series.
//
// Each moment is two files: balls_<tag>.vtp (balls as vertices; point data radius, velocity,
// spin and, when known, the field coefficient) and bonds_<tag>.vtp (every bond as a line
// between its balls; cell data state and normal_force_n). Both carry field data TimeValue
// (s, ParaView's time), plate_displacement_m and plate_force_n. Bond state codes: 0 intact,
// 1 broken in tension, 2 broken in shear.
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "dem/vec3.hpp"

namespace rftdem::dem {

class Scene;

// The state of a scene at one moment, copied so that it can be written later (the peak is
// known only once the force has fallen).
struct Snapshot {
    std::string tag;  // part of the file names: "d0.0100", "peak", "failure", "stop"
    double time_s = 0, plate_displacement_m = 0, plate_force_n = 0;
    std::vector<Vec3> position, velocity, spin;
    std::vector<Vec3> displacement;           // from the start of loading; empty = not written
    std::vector<double> radius, coefficient;  // coefficient: empty = not written
    std::vector<std::int64_t> bond_ball_a, bond_ball_b;
    std::vector<std::int32_t> bond_state;     // 0 intact, 1 broken in tension, 2 in shear
    std::vector<double> bond_normal_force_n;  // tension positive, 0 once broken
    // magnitudes of the shear force and the bending moment, the twist moment; 0 once broken
    std::vector<double> bond_shear_force_n, bond_bending_moment_nm, bond_twist_moment_nm;
    // The touching ball-ball contacts without a bond: pairs and force magnitudes (N).
    std::vector<std::int64_t> contact_ball_a, contact_ball_b;
    std::vector<double> contact_normal_force_n, contact_shear_force_n;
    // The plates (the scene's walls): the height of each and the force the balls push on it.
    std::vector<double> plate_z_m, plate_force_z_n;
};

Snapshot capture(const Scene&, const std::vector<double>& coefficient, std::string tag,
                 double plate_displacement_m, double plate_force_n);

// The four .vtp files of one moment (balls, bonds, contacts, plates), in `directory`.
void write_vtp(const Snapshot&, const std::filesystem::path& directory);

// Points as vertices with named per-point arrays (components 1 or 3, values interleaved), in
// the same format: for clouds that are not a crush, such as a random field on ball centres.
struct PointArray {
    std::string name;
    int components;
    const std::vector<double>* values;
};
void write_vtp_points(const std::filesystem::path& path, const std::vector<Vec3>& points,
                      const std::vector<PointArray>& arrays);

// The time series of one crush: each snapshot is written at once, and the collections
// balls.pvd and bonds.pvd (ordered by time) plus moments.csv are rewritten after each, so a
// run killed in the middle leaves a readable series.
class VtkSeries {
  public:
    explicit VtkSeries(std::filesystem::path directory);
    void add(const Snapshot&);
    const std::filesystem::path& directory() const { return directory_; }

  private:
    struct Moment {
        std::string tag;
        double time_s, displacement_m, force_n;
    };
    void write_collections() const;
    bool plates_ = false;  // the moments have plates (a scene with walls)
    std::filesystem::path directory_;
    std::vector<Moment> moments_;
};

// The raw bytes of one array as written by write_vtp: VTK's zlib block format (a UInt64
// header of block count, block size, last partial block size and compressed sizes, then the
// compressed blocks). Exposed for the round-trip test.
std::string compress_vtk_block(const void* data, std::size_t bytes);
std::string decompress_vtk_block(const std::string& encoded);

}  // namespace rftdem::dem
