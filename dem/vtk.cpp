#include "dem/vtk.hpp"

#include <zlib.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <stdexcept>
#include <string_view>
#include <utility>

#include <fmt/format.h>

#include "dem/scene.hpp"

namespace rftdem::dem {

namespace {

// VTK's default block size for compressed arrays.
constexpr std::size_t kBlockBytes = 1 << 15;

void append_u64(std::string& out, std::uint64_t v) {
    char b[8];
    std::memcpy(b, &v, 8);  // the host's order: the files declare LittleEndian (x86-64, ARM64)
    out.append(b, 8);
}

std::uint64_t read_u64(const std::string& s, std::size_t at) {
    if (at + 8 > s.size()) throw std::runtime_error("VTK block: header truncated");
    std::uint64_t v;
    std::memcpy(&v, s.data() + at, 8);
    return v;
}

// One array of the appended section: its XML element and its offset in the binary blob.
struct Array {
    std::string name, type;
    int components;
    std::size_t offset;
};

class Writer {
  public:
    template <class T>
    Array add(std::string name, const char* type, int components, const std::vector<T>& values) {
        Array a{std::move(name), type, components, blob_.size()};
        blob_ += compress_vtk_block(values.data(), values.size() * sizeof(T));
        return a;
    }
    Array add_vec3(std::string name, const std::vector<Vec3>& values);
    const std::string& blob() const { return blob_; }

  private:
    std::string blob_;
};

std::vector<double> flatten(const std::vector<Vec3>& values);

Array Writer::add_vec3(std::string name, const std::vector<Vec3>& values) {
    return add(std::move(name), "Float64", 3, flatten(values));
}

// tuples > 0 is written out: field data has no piece to take its length from.
std::string element(const Array& a, const char* indent, std::size_t tuples = 0) {
    std::string name = a.name.empty() ? "" : fmt::format(" Name=\"{}\"", a.name);
    if (tuples > 0) name += fmt::format(" NumberOfTuples=\"{}\"", tuples);
    return fmt::format(
        "{}<DataArray type=\"{}\"{} NumberOfComponents=\"{}\" format=\"appended\" "
        "offset=\"{}\"/>\n",
        indent, a.type, name, a.components, a.offset);
}

void write_file(const std::filesystem::path& path, const std::string& xml,
                const std::string& blob) {
    const auto tmp = std::filesystem::path(path).concat(".part");
    {
        std::ofstream out(tmp, std::ios::binary);
        if (!out) throw std::runtime_error("cannot write VTK file " + path.string());
        out << xml << "  <AppendedData encoding=\"raw\">\n   _";
        out.write(blob.data(), static_cast<std::streamsize>(blob.size()));
        out << "\n  </AppendedData>\n</VTKFile>\n";
        out.close();  // the last buffer is written here: its failure (a full disk) counts too
        if (!out) throw std::runtime_error("cannot write VTK file " + path.string());
    }
    std::filesystem::rename(tmp, path);  // a reader never sees half a file
}

// A small text file, written whole or not at all.
void write_text_file(const std::filesystem::path& path, const std::string& text) {
    const auto tmp = std::filesystem::path(path).concat(".part");
    {
        std::ofstream out(tmp);
        out << text;
        out.close();
        if (!out) throw std::runtime_error("cannot write " + path.string());
    }
    std::filesystem::rename(tmp, path);
}

std::string header() {
    return "<?xml version=\"1.0\"?>\n"
           "<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\" "
           "header_type=\"UInt64\" compressor=\"vtkZLibDataCompressor\">\n"
           "  <PolyData>\n";
}

// Field data: the moment's time (TimeValue is the name ParaView reads as time), plate travel
// and force, one tuple each.
std::string field_data(Writer& w, const Snapshot& s) {
    std::string xml = "    <FieldData>\n";
    for (const auto& [name, value] : {std::pair<const char*, double>{"TimeValue", s.time_s},
                                      {"plate_displacement_m", s.plate_displacement_m},
                                      {"plate_force_n", s.plate_force_n}})
        xml += element(w.add(name, "Float64", 1, std::vector<double>{value}), "      ", 1);
    return xml + "    </FieldData>\n";
}

std::vector<double> flatten(const std::vector<Vec3>& values) {
    std::vector<double> flat;
    flat.reserve(3 * values.size());
    for (const Vec3& v : values) flat.insert(flat.end(), {v.x, v.y, v.z});
    return flat;
}

// Vertices with point data; `field` is the FieldData element ("" for none).
void write_point_cloud(const std::filesystem::path& path, Writer& w, std::string field,
                       const std::vector<Vec3>& points, const std::vector<PointArray>& arrays) {
    const std::size_t n = points.size();
    std::string xml = header() + field;
    xml += fmt::format(
        "    <Piece NumberOfPoints=\"{0}\" NumberOfVerts=\"{0}\" NumberOfLines=\"0\" "
        "NumberOfStrips=\"0\" NumberOfPolys=\"0\">\n",
        n);
    std::string roles;
    for (const PointArray& a : arrays) {
        if (a.values->size() != n * static_cast<std::size_t>(a.components))
            throw std::invalid_argument("VTK output: array " + a.name + " has " +
                                        std::to_string(a.values->size()) + " values for " +
                                        std::to_string(n) + " points");
        // The first scalar and the first vector are the ones a reader shows by default.
        const char* role = a.components == 1 ? " Scalars=" : " Vectors=";
        if (roles.find(role) == std::string::npos) roles += fmt::format("{}\"{}\"", role, a.name);
    }
    xml += "      <PointData" + roles + ">\n";
    for (const PointArray& a : arrays)
        xml += element(w.add(a.name, "Float64", a.components, *a.values), "        ");
    xml += "      </PointData>\n      <Points>\n";
    xml += element(w.add_vec3("", points), "        ");
    xml += "      </Points>\n      <Verts>\n";
    std::vector<std::int64_t> ids(n), offsets(n);
    for (std::size_t i = 0; i < n; ++i) {
        ids[i] = static_cast<std::int64_t>(i);
        offsets[i] = static_cast<std::int64_t>(i + 1);
    }
    xml += element(w.add("connectivity", "Int64", 1, ids), "        ");
    xml += element(w.add("offsets", "Int64", 1, offsets), "        ");
    xml += "      </Verts>\n    </Piece>\n  </PolyData>\n";
    write_file(path, xml, w.blob());
}

void write_balls(const Snapshot& s, const std::filesystem::path& path) {
    Writer w;
    const std::vector<double> velocity = flatten(s.velocity), spin = flatten(s.spin);
    std::vector<double> id(s.position.size());
    for (std::size_t i = 0; i < id.size(); ++i) id[i] = static_cast<double>(i);
    const std::vector<double> displacement = flatten(s.displacement);
    std::vector<PointArray> arrays{{"id", 1, &id},
                                   {"radius_m", 1, &s.radius},
                                   {"velocity_m_per_s", 3, &velocity},
                                   {"spin_rad_per_s", 3, &spin}};
    if (s.displacement.size() == s.position.size())
        arrays.push_back({"displacement_m", 3, &displacement});
    if (s.coefficient.size() == s.position.size())
        arrays.push_back({"coefficient", 1, &s.coefficient});
    std::string field = field_data(w, s);
    write_point_cloud(path, w, std::move(field), s.position, arrays);
}

// Lines between ball indices over the balls' points, with per-line arrays: bonds, contacts.
struct LineArray {
    const char* name;
    const char* type;  // "Int32" or "Float64"
    const std::vector<std::int32_t>* ints;
    const std::vector<double>* reals;
};
void write_lines(const Snapshot& s, const std::filesystem::path& path,
                 const std::vector<std::int64_t>& from, const std::vector<std::int64_t>& to,
                 const std::vector<LineArray>& arrays) {
    Writer w;
    const std::size_t n = s.position.size(), m = from.size();
    std::string xml = header() + field_data(w, s);
    xml += fmt::format(
        "    <Piece NumberOfPoints=\"{}\" NumberOfVerts=\"0\" NumberOfLines=\"{}\" "
        "NumberOfStrips=\"0\" NumberOfPolys=\"0\">\n",
        n, m);
    xml += fmt::format("      <CellData Scalars=\"{}\">\n", arrays.front().name);
    for (const LineArray& a : arrays)
        xml += a.ints ? element(w.add(a.name, a.type, 1, *a.ints), "        ")
                      : element(w.add(a.name, a.type, 1, *a.reals), "        ");
    xml += "      </CellData>\n      <Points>\n";
    xml += element(w.add_vec3("", s.position), "        ");
    xml += "      </Points>\n      <Lines>\n";
    std::vector<std::int64_t> ids(2 * m), offsets(m);
    for (std::size_t k = 0; k < m; ++k) {
        ids[2 * k] = from[k];
        ids[2 * k + 1] = to[k];
        offsets[k] = static_cast<std::int64_t>(2 * k + 2);
    }
    xml += element(w.add("connectivity", "Int64", 1, ids), "        ");
    xml += element(w.add("offsets", "Int64", 1, offsets), "        ");
    xml += "      </Lines>\n    </Piece>\n  </PolyData>\n";
    write_file(path, xml, w.blob());
}

void write_contacts(const Snapshot& s, const std::filesystem::path& path) {
    write_lines(s, path, s.contact_ball_a, s.contact_ball_b,
                {{"normal_force_n", "Float64", nullptr, &s.contact_normal_force_n},
                 {"shear_force_n", "Float64", nullptr, &s.contact_shear_force_n}});
}

void write_bonds(const Snapshot& s, const std::filesystem::path& path) {
    write_lines(s, path, s.bond_ball_a, s.bond_ball_b,
                {{"state", "Int32", &s.bond_state, nullptr},
                 {"normal_force_n", "Float64", nullptr, &s.bond_normal_force_n},
                 {"shear_force_n", "Float64", nullptr, &s.bond_shear_force_n},
                 {"bending_moment_nm", "Float64", nullptr, &s.bond_bending_moment_nm},
                 {"twist_moment_nm", "Float64", nullptr, &s.bond_twist_moment_nm}});
}

// The plates as squares (one polygon each, at their heights, as wide as the particle plus a
// tenth) with cell data force_z_n: what the balls push on each along z.
void write_plates(const Snapshot& s, const std::filesystem::path& path) {
    Writer w;
    double half = 0;
    for (std::size_t i = 0; i < s.position.size(); ++i)
        half = std::max({half, std::abs(s.position[i].x) + s.radius[i],
                         std::abs(s.position[i].y) + s.radius[i]});
    half *= 1.1;
    const std::size_t n = s.plate_z_m.size();
    std::vector<Vec3> corners;
    std::vector<std::int64_t> ids, offsets;
    for (std::size_t k = 0; k < n; ++k) {
        for (const auto& [x, y] :
             {std::pair{-half, -half}, {half, -half}, {half, half}, {-half, half}}) {
            ids.push_back(static_cast<std::int64_t>(corners.size()));
            corners.push_back({x, y, s.plate_z_m[k]});
        }
        offsets.push_back(static_cast<std::int64_t>(ids.size()));
    }
    std::string xml = header() + field_data(w, s);
    xml += fmt::format(
        "    <Piece NumberOfPoints=\"{}\" NumberOfVerts=\"0\" NumberOfLines=\"0\" "
        "NumberOfStrips=\"0\" NumberOfPolys=\"{}\">\n",
        corners.size(), n);
    xml += "      <CellData Scalars=\"force_z_n\">\n";
    xml += element(w.add("force_z_n", "Float64", 1, s.plate_force_z_n), "        ");
    xml += "      </CellData>\n      <Points>\n";
    xml += element(w.add_vec3("", corners), "        ");
    xml += "      </Points>\n      <Polys>\n";
    xml += element(w.add("connectivity", "Int64", 1, ids), "        ");
    xml += element(w.add("offsets", "Int64", 1, offsets), "        ");
    xml += "      </Polys>\n    </Piece>\n  </PolyData>\n";
    write_file(path, xml, w.blob());
}

}  // namespace

std::string compress_vtk_block(const void* data, std::size_t bytes) {
    const std::size_t blocks = (bytes + kBlockBytes - 1) / kBlockBytes;
    std::string head, body;
    append_u64(head, blocks);
    append_u64(head, kBlockBytes);
    append_u64(head, bytes % kBlockBytes);  // the last block's size if partial, else 0
    const auto* p = static_cast<const unsigned char*>(data);
    std::vector<unsigned char> out(compressBound(kBlockBytes));
    for (std::size_t b = 0; b < blocks; ++b) {
        const std::size_t size = std::min(kBlockBytes, bytes - b * kBlockBytes);
        uLongf out_size = static_cast<uLongf>(out.size());
        // Level 1: most of the gain (the connectivity and state arrays shrink 5-20x) at a
        // fraction of the default level's time.
        if (compress2(out.data(), &out_size, p + b * kBlockBytes, static_cast<uLong>(size), 1) !=
            Z_OK)
            throw std::runtime_error("VTK output: zlib compression failed");
        append_u64(head, out_size);
        body.append(reinterpret_cast<const char*>(out.data()), out_size);
    }
    return head + body;
}

std::string decompress_vtk_block(const std::string& encoded) {
    const std::uint64_t blocks = read_u64(encoded, 0), block = read_u64(encoded, 8),
                        last = read_u64(encoded, 16);
    std::size_t at = 24 + 8 * blocks;
    std::string out;
    for (std::uint64_t b = 0; b < blocks; ++b) {
        const std::uint64_t csize = read_u64(encoded, 24 + 8 * b);
        const std::uint64_t usize = (b + 1 == blocks && last != 0) ? last : block;
        if (at + csize > encoded.size()) throw std::runtime_error("VTK block: data truncated");
        std::string chunk(usize, '\0');
        uLongf got = static_cast<uLongf>(usize);
        if (uncompress(reinterpret_cast<unsigned char*>(chunk.data()), &got,
                       reinterpret_cast<const unsigned char*>(encoded.data() + at),
                       static_cast<uLong>(csize)) != Z_OK ||
            got != usize)
            throw std::runtime_error("VTK block: corrupt compressed data");
        out += chunk;
        at += csize;
    }
    return out;
}

Snapshot capture(const Scene& scene, const std::vector<double>& coefficient, std::string tag,
                 double plate_displacement_m, double plate_force_n) {
    Snapshot s;
    s.tag = std::move(tag);
    s.time_s = scene.time_s();
    s.plate_displacement_m = plate_displacement_m;
    s.plate_force_n = plate_force_n;
    s.position = scene.position;
    s.velocity = scene.velocity;
    s.spin = scene.spin;
    s.radius = scene.radius;
    if (coefficient.size() == scene.ball_count()) s.coefficient = coefficient;
    const std::size_t m = scene.bond_count();
    s.bond_ball_a.resize(m);
    s.bond_ball_b.resize(m);
    s.bond_normal_force_n.resize(m);
    s.bond_state.assign(m, 0);
    for (std::size_t k = 0; k < m; ++k) {
        s.bond_ball_a[k] = scene.bond_ball_a(k);
        s.bond_ball_b[k] = scene.bond_ball_b(k);
        const bool intact = scene.bond_intact(k);
        const BondState& b = scene.bond_state(k);
        s.bond_normal_force_n[k] = intact ? b.normal_force_n : 0.0;
        s.bond_shear_force_n.push_back(intact ? norm(b.shear_force) : 0.0);
        s.bond_bending_moment_nm.push_back(intact ? norm(b.bending_moment) : 0.0);
        s.bond_twist_moment_nm.push_back(intact ? b.twist_moment_nm : 0.0);
    }
    Scene::ContactForces contacts = scene.contact_forces();
    s.contact_ball_a = std::move(contacts.a);
    s.contact_ball_b = std::move(contacts.b);
    s.contact_normal_force_n = std::move(contacts.normal_n);
    s.contact_shear_force_n = std::move(contacts.shear_n);
    for (const Wall& w : scene.walls) {
        s.plate_z_m.push_back(w.point.z);
        s.plate_force_z_n.push_back(w.force_on_wall.z);
    }
    for (const BondEvent& e : scene.breaks) s.bond_state[e.bond] = e.tension ? 1 : 2;
    return s;
}

void write_vtp_points(const std::filesystem::path& path, const std::vector<Vec3>& points,
                      const std::vector<PointArray>& arrays) {
    Writer w;
    write_point_cloud(path, w, "", points, arrays);
}

void write_vtp(const Snapshot& s, const std::filesystem::path& directory) {
    write_balls(s, directory / ("balls_" + s.tag + ".vtp"));
    write_bonds(s, directory / ("bonds_" + s.tag + ".vtp"));
    write_contacts(s, directory / ("contacts_" + s.tag + ".vtp"));
    if (!s.plate_z_m.empty()) write_plates(s, directory / ("plates_" + s.tag + ".vtp"));
}

VtkSeries::VtkSeries(std::filesystem::path directory) : directory_(std::move(directory)) {
    std::filesystem::create_directories(directory_);
}

void VtkSeries::add(const Snapshot& s) {
    write_vtp(s, directory_);
    plates_ = plates_ || !s.plate_z_m.empty();
    auto same = std::find_if(moments_.begin(), moments_.end(),
                             [&](const Moment& m) { return m.tag == s.tag; });
    const Moment m{s.tag, s.time_s, s.plate_displacement_m, s.plate_force_n};
    if (same != moments_.end())
        *same = m;
    else
        moments_.push_back(m);
    std::stable_sort(moments_.begin(), moments_.end(),
                     [](const Moment& a, const Moment& b) { return a.time_s < b.time_s; });
    write_collections();
}

void VtkSeries::write_collections() const {
    for (const char* kind : {"balls", "bonds", "contacts", "plates"}) {
        if (std::string_view(kind) == "plates" && !plates_) continue;
        std::string xml =
            "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\" "
            "byte_order=\"LittleEndian\">\n  <Collection>\n";
        for (const Moment& m : moments_)
            xml += fmt::format(
                "    <DataSet timestep=\"{:.9g}\" group=\"\" part=\"0\" file=\"{}_{}.vtp\"/>\n",
                m.time_s, kind, m.tag);
        xml += "  </Collection>\n</VTKFile>\n";
        write_text_file(directory_ / (std::string(kind) + ".pvd"), xml);
    }
    std::string csv = "tag,time_s,plate_displacement_m,plate_force_n\n";
    for (const Moment& m : moments_)
        csv +=
            fmt::format("{},{:.9g},{:.9g},{:.9g}\n", m.tag, m.time_s, m.displacement_m, m.force_n);
    write_text_file(directory_ / "moments.csv", csv);
}

}  // namespace rftdem::dem
