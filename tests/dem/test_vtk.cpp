// ParaView output: the compressed block format round-trips, every array of a .vtp file decodes
// to what the scene held, and a crush writes its series (ratios, peak, end) with a .pvd index.
// VTK's own XML reader reads the files of a whole study in run:vtk_readback.
#include <catch2/catch.hpp>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>

#include "dem/crush.hpp"
#include "dem/scene.hpp"
#include "dem/vtk.hpp"
#include "lattice.hpp"

using namespace rftdem::dem;

namespace {
std::string slurp(const std::filesystem::path& p) {
    std::ifstream in(p, std::ios::binary);
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
}

// Reads one appended array of a .vtp file by its Name (or, for the points, by the element
// that holds it): the offset in its XML element, the block header at that offset, the blocks.
template <class T>
std::vector<T> read_array(const std::string& file, const std::string& locator) {
    const std::size_t at = file.find(locator);
    REQUIRE(at != std::string::npos);
    const std::size_t off_at = file.find("offset=\"", at) + 8;
    const std::size_t offset = std::stoull(file.substr(off_at, file.find('"', off_at) - off_at));
    const std::size_t blob = file.find("<AppendedData encoding=\"raw\">");
    REQUIRE(blob != std::string::npos);
    const std::size_t base = file.find('_', blob) + 1 + offset;
    std::uint64_t blocks;
    std::memcpy(&blocks, file.data() + base, 8);
    std::size_t length = 24 + 8 * blocks;
    for (std::uint64_t b = 0; b < blocks; ++b) {
        std::uint64_t c;
        std::memcpy(&c, file.data() + base + 24 + 8 * b, 8);
        length += c;
    }
    const std::string raw = decompress_vtk_block(file.substr(base, length));
    REQUIRE(raw.size() % sizeof(T) == 0);
    std::vector<T> v(raw.size() / sizeof(T));
    std::memcpy(v.data(), raw.data(), raw.size());
    return v;
}
}  // namespace

TEST_CASE("VTK zlib blocks round-trip at every block boundary", "[dem][vtk]") {
    std::mt19937_64 rng(7);
    // 0 bytes, one partial block, exactly one block (the last-block size is then 0), and
    // several blocks with a partial last one.
    for (std::size_t bytes :
         {std::size_t{0}, std::size_t{1000}, std::size_t{1} << 15, (std::size_t{3} << 15) + 17}) {
        std::string data(bytes, '\0');
        for (char& c : data) c = static_cast<char>(rng() % 7);  // compressible, not constant
        const std::string encoded = compress_vtk_block(data.data(), data.size());
        std::uint64_t blocks, last;
        std::memcpy(&blocks, encoded.data(), 8);
        std::memcpy(&last, encoded.data() + 16, 8);
        CHECK(blocks == (bytes + (1 << 15) - 1) / (1 << 15));
        CHECK(last == bytes % (1 << 15));
        CHECK(decompress_vtk_block(encoded) == data);
    }
}

TEST_CASE("a .vtp moment holds every ball and bond with their data", "[dem][vtk]") {
    Scene s;
    s.add_ball({0, 0, 0}, 3e-5, 2650);
    s.add_ball({6e-5, 0, 0}, 3e-5, 2650);
    s.add_ball({0, 6e-5, 0}, 3.5e-5, 2650);
    s.add_bond(0, 1, {});
    s.add_bond(0, 2, {});
    s.velocity[1] = {1, 2, 3};
    s.spin[2] = {-4, 5, -6};
    const auto dir = std::filesystem::temp_directory_path() / "rftdem-test-vtp";
    std::filesystem::remove_all(dir);
    std::filesystem::create_directories(dir);
    Snapshot snap = capture(s, {0.5, 1.0, 1.5}, "t", 1e-6, 2.5);
    write_vtp(snap, dir);
    const std::string balls = slurp(dir / "balls_t.vtp"), bonds = slurp(dir / "bonds_t.vtp");
    CHECK(balls.find("<VTKFile type=\"PolyData\"") != std::string::npos);
    CHECK(balls.find("compressor=\"vtkZLibDataCompressor\"") != std::string::npos);
    CHECK(balls.find("NumberOfPoints=\"3\" NumberOfVerts=\"3\"") != std::string::npos);
    // The values are stored in binary: they come back bit for bit.
    CHECK(read_array<double>(balls, "Name=\"radius_m\"") ==
          std::vector<double>{3e-5, 3e-5, 3.5e-5});
    CHECK(read_array<double>(balls, "Name=\"velocity_m_per_s\"") ==
          std::vector<double>{0, 0, 0, 1, 2, 3, 0, 0, 0});
    CHECK(read_array<double>(balls, "Name=\"spin_rad_per_s\"") ==
          std::vector<double>{0, 0, 0, 0, 0, 0, -4, 5, -6});
    CHECK(read_array<double>(balls, "Name=\"coefficient\"") == std::vector<double>{0.5, 1, 1.5});
    CHECK(read_array<double>(balls, "<Points>") ==
          std::vector<double>{0, 0, 0, 6e-5, 0, 0, 0, 6e-5, 0});
    CHECK(read_array<std::int64_t>(balls, "Name=\"offsets\"") ==
          std::vector<std::int64_t>{1, 2, 3});
    CHECK(read_array<double>(balls, "Name=\"TimeValue\"") == std::vector<double>{0});
    CHECK(read_array<double>(balls, "Name=\"plate_force_n\"") == std::vector<double>{2.5});
    CHECK(bonds.find("NumberOfPoints=\"3\" NumberOfVerts=\"0\" NumberOfLines=\"2\"") !=
          std::string::npos);
    CHECK(read_array<std::int64_t>(bonds, "Name=\"connectivity\"") ==
          std::vector<std::int64_t>{0, 1, 0, 2});
    CHECK(read_array<std::int64_t>(bonds, "Name=\"offsets\"") == std::vector<std::int64_t>{2, 4});
    CHECK(read_array<std::int32_t>(bonds, "Name=\"state\"") == std::vector<std::int32_t>{0, 0});
    CHECK(read_array<double>(bonds, "Name=\"plate_displacement_m\"") == std::vector<double>{1e-6});
    std::filesystem::remove_all(dir);
}

TEST_CASE("a crush writes its ParaView series: ratios, peak and end, indexed by time",
          "[dem][vtk]") {
    // The lattice particle that fails by a force drop (test_crush.cpp): the peak lies strictly
    // between the start and the failure.
    const Specimen sp = carve(testing::cubic_lattice(7, 3.5e-5), 0.45e-3, 0.05);
    CrushSettings cs;
    cs.plate_velocity_m_per_s = 0.5;
    cs.vtk_interval_ratio = 0.01;
    const auto dir = std::filesystem::temp_directory_path() / "rftdem-test-vtk-crush";
    std::filesystem::remove_all(dir);
    cs.vtk_directory = dir.string();
    cs.vtk_displacement_ratios = {0.0};
    cs.vtk_at_peak = true;
    cs.vtk_at_stop = true;
    cs.vtk_peak_stride = 1;  // a copy at every rise: the peak moment is the peak itself
    const CrushResult r = crush(sp, Material{}, BondProperties::uniform(sp.bond_count()), cs);
    REQUIRE(r.failed_by_drop);
    const std::string end = "failure";
    // The listed ratio 0 and the interval's 0 are one moment; the interval's next is 0.01 d.
    for (const std::string tag : {"d0.0000", "d0.0100", "peak", "failure"}) {
        CHECK(std::filesystem::exists(dir / ("balls_" + tag + ".vtp")));
        CHECK(std::filesystem::exists(dir / ("bonds_" + tag + ".vtp")));
    }
    const std::string peak = slurp(dir / "balls_peak.vtp");
    CHECK(read_array<double>(peak, "Name=\"plate_force_n\"") ==
          std::vector<double>{r.peak_force_n});
    CHECK(read_array<double>(peak, "Name=\"plate_displacement_m\"") ==
          std::vector<double>{r.displacement_at_peak_m});
    // The collection lists the moments in time order: start, peak, end.
    const std::string pvd = slurp(dir / "balls.pvd");
    const auto a = pvd.find("balls_d0.0000.vtp"), b = pvd.find("balls_peak.vtp"),
               c = pvd.find("balls_" + end + ".vtp");
    CHECK(a != std::string::npos);
    CHECK(b != std::string::npos);
    CHECK(c != std::string::npos);
    CHECK(a < b);
    CHECK(b < c);
    CHECK(slurp(dir / "moments.csv").rfind("tag,time_s,plate_displacement_m,plate_force_n\n", 0) ==
          0);
    std::filesystem::remove_all(dir);
}
