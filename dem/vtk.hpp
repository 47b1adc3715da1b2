#pragma once
// Legacy VTK (ASCII POLYDATA) output for ParaView: balls as points with radius,
// velocity, spin and an optional per-ball coefficient; bonds as lines with their state.
#include <filesystem>
#include <vector>

namespace rftdem::dem {

class Scene;

// coefficient: optional per-ball scalar (e.g. the material coefficient), empty = omitted.
void write_vtk_balls(const Scene&, const std::filesystem::path&,
                     const std::vector<double>& coefficient = {});
// Every bond as a line; cell data "state": 0 intact, 1 broken in tension, 2 broken in
// shear; "normal_force_n" (tension positive, 0 once broken).
void write_vtk_bonds(const Scene&, const std::filesystem::path&);

}  // namespace rftdem::dem
