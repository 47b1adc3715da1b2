// The only translation unit that sees HDF5 (DESIGN.md: heavy headers confined to one .cpp).
#include "uq/store/results_store.hpp"
#include "uq/stats/control_variate.hpp"
#include "uq/store/hdf5_file.hpp"
#include "uq/store/metrics.hpp"

#include "uq/study/paths.hpp"
#include "uq/study/study.hpp"

#include <H5Cpp.h>
#include <fcntl.h>
#include <signal.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <map>
#include <mutex>
#include <set>
#include <stdexcept>
#include <system_error>
#include <thread>
#include <tuple>
#include <type_traits>

namespace rftdem::uq {

namespace {
std::atomic<bool> exit_cleanup_unsafe{false};
}
bool hdf5_exit_cleanup_unsafe() { return exit_cleanup_unsafe.load(); }
void mark_hdf5_exit_cleanup_unsafe() { exit_cleanup_unsafe.store(true); }

namespace {

constexpr int schema_version = 1;
constexpr double not_a_number = std::numeric_limits<double>::quiet_NaN();

// One lock for every HDF5 call in the process: the Debian HDF5 build is not thread-safe.
std::mutex& hdf5_mutex() {
    static std::mutex mutex;
    return mutex;
}

std::runtime_error hdf5_error(const std::filesystem::path& path, const char* what,
                              const H5::Exception& e) {
    return std::runtime_error(path.string() + ": " + what + " (HDF5: " + e.getFuncName() + ": " +
                              e.getDetailMsg() + ")");
}

std::runtime_error system_error(const std::string& what) {
    return std::runtime_error(what + ": " + std::strerror(errno));
}

// ---- HDF5 types of the C++ column types ----
template <class T>
struct Hdf5Type;
template <>
struct Hdf5Type<double> {
    static const H5::PredType& memory() { return H5::PredType::NATIVE_DOUBLE; }
    static const H5::PredType& file() { return H5::PredType::IEEE_F64LE; }
};
template <>
struct Hdf5Type<int> {
    static_assert(sizeof(int) == 4);
    static const H5::PredType& memory() { return H5::PredType::NATIVE_INT; }
    static const H5::PredType& file() { return H5::PredType::STD_I32LE; }
};
template <>
struct Hdf5Type<std::uint64_t> {
    static const H5::PredType& memory() { return H5::PredType::NATIVE_UINT64; }
    static const H5::PredType& file() { return H5::PredType::STD_U64LE; }
};
template <>
struct Hdf5Type<std::int64_t> {
    static const H5::PredType& memory() { return H5::PredType::NATIVE_INT64; }
    static const H5::PredType& file() { return H5::PredType::STD_I64LE; }
};
template <>
struct Hdf5Type<std::uint8_t> {
    static const H5::PredType& memory() { return H5::PredType::NATIVE_UINT8; }
    static const H5::PredType& file() { return H5::PredType::STD_U8LE; }
};

H5::StrType string_type() {
    H5::StrType type(H5::PredType::C_S1, H5T_VARIABLE);
    type.setCset(H5T_CSET_UTF8);
    return type;
}

// Variable-length strings pass through HDF5's type-conversion buffer, 1 MiB by default and
// zeroed on every write or read: that dominated the cost of a commit (40 ms of 45). The
// strings here are short, so a 4 KiB buffer does (HDF5 strip-mines larger selections).
const H5::DSetMemXferPropList& string_transfer() {
    static const H5::DSetMemXferPropList transfer = [] {
        H5::DSetMemXferPropList list;
        list.setBuffer(4096, nullptr, nullptr);
        return list;
    }();
    return transfer;
}

void write_string_attribute(const H5::H5Object& object, const char* name,
                            const std::string& value) {
    const H5::StrType type = string_type();
    H5::Attribute attribute = object.createAttribute(name, type, H5::DataSpace(H5S_SCALAR));
    attribute.write(type, value);
}

template <class T>
void write_scalar_attribute(const H5::H5Object& object, const std::string& name, T value) {
    H5::Attribute attribute =
        object.createAttribute(name, Hdf5Type<T>::file(), H5::DataSpace(H5S_SCALAR));
    attribute.write(Hdf5Type<T>::memory(), &value);
}

// Overwrites an existing scalar attribute in place (allowed while appending in SWMR mode, where
// no attribute may be created).
template <class T>
void update_scalar_attribute(const H5::H5Object& object, const char* name, T value) {
    object.openAttribute(name).write(Hdf5Type<T>::memory(), &value);
}

template <class T>
T read_scalar_attribute(const H5::H5Object& object, const char* name) {
    T value{};
    object.openAttribute(name).read(Hdf5Type<T>::memory(), &value);
    return value;
}

void write_string_dataset(const H5::Group& group, const char* name, const std::string& value) {
    const H5::StrType type = string_type();
    H5::DataSet dataset = group.createDataSet(name, type, H5::DataSpace(H5S_SCALAR));
    dataset.write(value, type, H5::DataSpace::ALL, H5::DataSpace::ALL, string_transfer());
}

std::string read_string_dataset(const H5::Group& group, const char* name) {
    std::string value;
    H5::DataSet dataset = group.openDataSet(name);
    dataset.read(value, string_type(), H5::DataSpace::ALL, H5::DataSpace::ALL, string_transfer());
    return value;
}

void write_string_column(const H5::Group& group, const char* name,
                         const std::vector<std::string>& values, const char* description) {
    const H5::StrType type = string_type();
    const hsize_t dims[1] = {values.size()};
    H5::DataSet dataset = group.createDataSet(name, type, H5::DataSpace(1, dims));
    std::vector<const char*> pointers;
    pointers.reserve(values.size());
    for (const std::string& v : values) pointers.push_back(v.c_str());
    if (!values.empty()) {
        dataset.write(pointers.data(), type, H5::DataSpace::ALL, H5::DataSpace::ALL,
                      string_transfer());
    }
    write_string_attribute(dataset, "unit", "");
    write_string_attribute(dataset, "description", description);
}

hsize_t rank_one_length(const H5::DataSet& dataset, const std::string& name) {
    const H5::DataSpace space = dataset.getSpace();
    if (space.getSimpleExtentNdims() != 1) {
        throw std::runtime_error("dataset " + name + " is not one-dimensional");
    }
    hsize_t length = 0;
    space.getSimpleExtentDims(&length);
    return length;
}

std::vector<std::string> read_string_column(const H5::Group& group, const char* name) {
    const H5::StrType type = string_type();
    H5::DataSet dataset = group.openDataSet(name);
    const hsize_t length = rank_one_length(dataset, name);
    std::vector<std::string> values(length);
    if (length == 0) return values;
    std::vector<char*> buffer(length, nullptr);
    dataset.read(buffer.data(), type, H5::DataSpace::ALL, H5::DataSpace::ALL, string_transfer());
    for (hsize_t k = 0; k < length; ++k) values[k] = buffer[k] ? buffer[k] : "";
    H5::DataSet::vlenReclaim(buffer.data(), type, dataset.getSpace());
    return values;
}

template <class T>
void write_column(const H5::Group& group, const std::string& name, const std::vector<T>& values,
                  const char* unit, const char* description) {
    const hsize_t dims[1] = {values.size()};
    H5::DataSet dataset = group.createDataSet(name, Hdf5Type<T>::file(), H5::DataSpace(1, dims));
    if (!values.empty()) dataset.write(values.data(), Hdf5Type<T>::memory());
    write_string_attribute(dataset, "unit", unit);
    write_string_attribute(dataset, "description", description);
}

// The first `expected_length` values (all of them for max()). A growing dataset may hold more
// than its group's count says: the start of a row whose append did not finish, which is not
// part of the file.
template <class T>
std::vector<T> read_column(const H5::Group& group, const std::string& name,
                           std::size_t expected_length) {
    H5::DataSet dataset = group.openDataSet(name);
    const hsize_t length = rank_one_length(dataset, name);
    if (expected_length != std::numeric_limits<std::size_t>::max() && length < expected_length) {
        throw std::runtime_error("dataset " + name + " has " + std::to_string(length) +
                                 " rows, expected " + std::to_string(expected_length));
    }
    const hsize_t n =
        expected_length == std::numeric_limits<std::size_t>::max() ? length : expected_length;
    std::vector<T> values(n);
    if (n == 0) return values;
    H5::DataSpace file_space = dataset.getSpace();
    const hsize_t start = 0;
    file_space.selectHyperslab(H5S_SELECT_SET, &n, &start);
    const H5::DataSpace memory_space(1, &n);
    dataset.read(values.data(), Hdf5Type<T>::memory(), memory_space, file_space);
    return values;
}

// ---- growing datasets: /realizations and /field_draws append in place ----
// Chunked with an unlimited extent. Chunks of 256 rows (2 KiB of doubles) for the per-row
// columns, 8192 values for the concatenated curves and breaks: a small file stays small and a
// 10^4-row file is a few hundred chunks per column.
constexpr hsize_t kRowChunk = 256, kValueChunk = 8192;

template <class T>
void create_growing(const H5::Group& group, const std::string& name, hsize_t chunk,
                    const char* unit, const char* description) {
    const hsize_t zero = 0, unlimited = H5S_UNLIMITED;
    const H5::DataSpace space(1, &zero, &unlimited);
    H5::DSetCreatPropList properties;
    properties.setChunk(1, &chunk);
    H5::DataSet dataset = group.createDataSet(name, Hdf5Type<T>::file(), space, properties);
    write_string_attribute(dataset, "unit", unit);
    write_string_attribute(dataset, "description", description);
}

// Writes `values` at [at, at + n) of a growing dataset and sets its extent to at + n, so the
// unfinished row a failed append left behind is overwritten or cut off.
template <class T>
void put(const H5::Group& group, const std::string& name, hsize_t at,
         const std::vector<T>& values) {
    H5::DataSet dataset = group.openDataSet(name);
    const hsize_t n = values.size(), end = at + n;
    if (H5Dset_extent(dataset.getId(), &end) < 0)
        throw H5::DataSetIException("put", "cannot set the extent of " + name);
    if (n == 0) return;
    H5::DataSpace file_space = dataset.getSpace();
    file_space.selectHyperslab(H5S_SELECT_SET, &n, &at);
    const H5::DataSpace memory_space(1, &n);
    dataset.write(values.data(), Hdf5Type<T>::memory(), memory_space, file_space);
}

// ---- /realizations: the record's columns (uq/store/record.hpp lists them once) ----
// HDF5 has no bool: flags are stored as uint8.
template <class T>
using Stored = std::conditional_t<std::is_same_v<T, bool>, std::uint8_t, T>;

template <class Record, class T>
void create_field_column(const H5::Group& group, const FieldColumn<T, Record>& c, hsize_t chunk) {
    create_growing<Stored<T>>(group, c.name, chunk, c.unit, c.description);
}

// Rows [at, at + rows.size()) of the column.
template <class Record, class T>
void put_field_column(const H5::Group& group, const std::vector<Record>& rows,
                      const FieldColumn<T, Record>& c, hsize_t at) {
    std::vector<Stored<T>> values;
    values.reserve(rows.size());
    for (const auto& r : rows) values.push_back(static_cast<Stored<T>>(c.get(r)));
    put(group, c.name, at, values);
}

template <class Record, class T>
void read_field_column(const H5::Group& group, std::vector<Record>& rows,
                       const FieldColumn<T, Record>& c) {
    const std::vector<Stored<T>> values = read_column<Stored<T>>(group, c.name, rows.size());
    for (std::size_t k = 0; k < rows.size(); ++k) {
        if constexpr (std::is_same_v<T, bool>)
            c.field(rows[k]) = values[k] != 0;
        else
            c.field(rows[k]) = values[k];
    }
}

// Row k's variable-length part is [offsets[k], offsets[k+1]) of the concatenated datasets.
std::vector<std::uint64_t> read_offsets(const H5::Group& group, const char* name, std::size_t rows,
                                        std::size_t total) {
    const auto offsets = read_column<std::uint64_t>(group, name, rows + 1);
    if (offsets.front() != 0 || offsets.back() > total ||
        !std::is_sorted(offsets.begin(), offsets.end()))
        throw std::runtime_error(std::string(name) + " do not index their datasets");
    return offsets;
}

// The sweep coordinates of each realization row (its sweep point's key values and its
// diameter), so that a partial file maps onto the grid without rebuilding it. From the stored
// study text; none when it is not a study (the store's unit tests store other texts).
struct RowCoordinates {
    std::vector<SweepPoint> points;
    std::size_t sizes = 0;
    std::vector<std::string> keys;  // the sweep's keys, in the points' order

    explicit RowCoordinates(const std::string& study_text) {
        try {
            const Study study = parse_study(study_text, "results.toml");
            points = sweep_points(study);
            sizes = study.specimen.diameters_mm.size();
        } catch (const std::exception&) {
            return;
        }
        if (points.empty() || sizes == 0) {
            points.clear();
            return;
        }
        for (const auto& [key, value] : points.front().assignments) keys.push_back(key);
    }
    bool any() const { return !points.empty(); }
    // Column `key` (or "diameter_mm") of the rows.
    std::vector<double> column(const std::string& key,
                               const std::vector<RealizationRecord>& rows) const {
        std::vector<double> values;
        values.reserve(rows.size());
        for (const auto& r : rows) {
            if (key == "diameter_mm") {
                values.push_back(r.diameter_m * 1e3);
                continue;
            }
            double v = not_a_number;
            const auto g = static_cast<std::size_t>(r.sweep_point) / sizes;
            if (g < points.size())
                for (const auto& [k, value] : points[g].assignments)
                    if (k == key) v = value;
            values.push_back(v);
        }
        return values;
    }
};

// What the growing datasets of /realizations hold: rows, curve points and breaks.
struct RealizationExtent {
    hsize_t rows = 0, curve_values = 0, breaks = 0;
};

void create_realizations(const H5::Group& group, const RowCoordinates& coordinates) {
    write_scalar_attribute<std::int64_t>(group, "count", 0);
    realization_columns().for_each(
        [&](const auto& c) { create_field_column(group, c, kRowChunk); });
    // Offsets are signed in the file (the values fit easily): numpy's np.repeat(x, np.diff(o))
    // refuses unsigned 64-bit counts. Files with unsigned offsets read the same.
    create_growing<std::int64_t>(
        group, "curve_offsets", kRowChunk, "1",
        "row k's curve is [curve_offsets[k], curve_offsets[k+1]) of the curve_ datasets");
    create_growing<double>(group, "curve_displacement_m", kValueChunk, "m",
                           "plate displacement of the down-sampled curves, concatenated");
    create_growing<double>(group, "curve_force_n", kValueChunk, "N",
                           "plate force of the down-sampled curves, concatenated");
    create_growing<std::int64_t>(
        group, "break_offsets", kRowChunk, "1",
        "row k's bond breaks are [break_offsets[k], break_offsets[k+1]) of the break_ datasets");
    break_columns().for_each([&](const auto& c) { create_field_column(group, c, kValueChunk); });
    const std::vector<std::uint64_t> zero{0};
    put(group, "curve_offsets", 0, zero);
    put(group, "break_offsets", 0, zero);
    if (!coordinates.any()) return;
    const H5::Group coords = group.createGroup("coordinates");
    create_growing<double>(coords, "diameter_mm", kRowChunk, "mm",
                           "particle diameter d of the row");
    for (const auto& key : coordinates.keys) {
        const auto [unit, description] = unit_and_description(key, "sweep coordinate");
        const std::string text = description + " of the row's sweep point";
        create_growing<double>(coords, dataset_name(key), kRowChunk, unit.c_str(), text.c_str());
    }
}

// Writes `rows` after what the file holds (`extent`, advanced). The caller then makes them
// durable and only then writes the count (Appender::commit_count): a reader that finds
// count = n reads rows [0, n), whatever a later unfinished append has begun to write.
void put_realizations(const H5::Group& group, const std::vector<RealizationRecord>& rows,
                      const RowCoordinates& coordinates, RealizationExtent& extent) {
    realization_columns().for_each(
        [&](const auto& c) { put_field_column(group, rows, c, extent.rows); });
    std::vector<std::uint64_t> curve_offsets, break_offsets;
    std::vector<double> displacement, force;
    std::vector<BreakRecord> breaks;
    for (const auto& r : rows) {
        displacement.insert(displacement.end(), r.curve_displacement_m.begin(),
                            r.curve_displacement_m.end());
        force.insert(force.end(), r.curve_force_n.begin(), r.curve_force_n.end());
        breaks.insert(breaks.end(), r.breaks.begin(), r.breaks.end());
        curve_offsets.push_back(extent.curve_values + displacement.size());
        break_offsets.push_back(extent.breaks + breaks.size());
    }
    put(group, "curve_offsets", extent.rows + 1, curve_offsets);
    put(group, "curve_displacement_m", extent.curve_values, displacement);
    put(group, "curve_force_n", extent.curve_values, force);
    put(group, "break_offsets", extent.rows + 1, break_offsets);
    break_columns().for_each(
        [&](const auto& c) { put_field_column(group, breaks, c, extent.breaks); });
    if (coordinates.any()) {
        const H5::Group coords = group.openGroup("coordinates");
        put(coords, "diameter_mm", extent.rows, coordinates.column("diameter_mm", rows));
        for (const auto& key : coordinates.keys)
            put(coords, dataset_name(key), extent.rows, coordinates.column(key, rows));
    }
    extent.rows += rows.size();
    extent.curve_values += displacement.size();
    extent.breaks += breaks.size();
}

// Files written before the crack records have none: their records read with no breaks.
void read_breaks(const H5::Group& group, std::vector<RealizationRecord>& records) {
    if (!group.nameExists("break_offsets")) return;
    const std::size_t stored = rank_one_length(group.openDataSet("break_step"), "break_step");
    const auto offsets = read_offsets(group, "break_offsets", records.size(), stored);
    std::vector<BreakRecord> all(offsets.back());
    break_columns().for_each([&](const auto& c) { read_field_column(group, all, c); });
    for (std::size_t k = 0; k < records.size(); ++k)
        records[k].breaks.assign(all.begin() + static_cast<std::ptrdiff_t>(offsets[k]),
                                 all.begin() + static_cast<std::ptrdiff_t>(offsets[k + 1]));
}

// A group's row count, bounded before anything is allocated for it: a damaged or crafted count
// can claim no more rows than the group's `column` dataset has, nor than the file has bytes.
std::size_t row_count(const H5::Group& group, const char* what, const char* column) {
    const auto count = read_scalar_attribute<std::int64_t>(group, "count");
    if (count < 0) throw std::runtime_error(std::string("negative ") + what + " count");
    const hsize_t length = rank_one_length(group.openDataSet(column), column);
    hsize_t bytes = 0;
    if (const hid_t file = H5Iget_file_id(group.getId()); file >= 0) {
        if (H5Fget_filesize(file, &bytes) < 0) bytes = 0;
        H5Fclose(file);  // the reference H5Iget_file_id took
    }
    const auto n = static_cast<std::uint64_t>(count);
    if (n > length || (bytes > 0 && n > bytes))
        throw std::runtime_error(std::string(what) + " count " + std::to_string(count) +
                                 " exceeds what the file holds (" + std::to_string(length) +
                                 " rows of " + column + ", " + std::to_string(bytes) + " bytes)");
    return static_cast<std::size_t>(n);
}

std::vector<RealizationRecord> read_realizations(const H5::Group& group) {
    std::vector<RealizationRecord> records(row_count(group, "realization", "realization"));
    realization_columns().for_each([&](const auto& c) { read_field_column(group, records, c); });
    const std::size_t stored =
        rank_one_length(group.openDataSet("curve_displacement_m"), "curve_displacement_m");
    const auto offsets = read_offsets(group, "curve_offsets", records.size(), stored);
    const auto displacement = read_column<double>(group, "curve_displacement_m", offsets.back());
    const auto force = read_column<double>(group, "curve_force_n", offsets.back());
    for (std::size_t k = 0; k < records.size(); ++k) {
        const auto begin = static_cast<std::ptrdiff_t>(offsets[k]);
        const auto end = static_cast<std::ptrdiff_t>(offsets[k + 1]);
        records[k].curve_displacement_m.assign(displacement.begin() + begin,
                                               displacement.begin() + end);
        records[k].curve_force_n.assign(force.begin() + begin, force.begin() + end);
    }
    read_breaks(group, records);
    return records;
}

// ---- /summary ----
// Columns of named values: union of the names over all rows, NaN where a row lacks one.
void write_named_columns(const H5::Group& group, const std::vector<std::vector<NamedValue>>& rows,
                         const char* description) {
    std::map<std::string, std::vector<double>> columns;
    for (std::size_t k = 0; k < rows.size(); ++k) {
        for (const NamedValue& nv : rows[k]) {
            auto [it, inserted] = columns.try_emplace(
                dataset_name(nv.name), std::vector<double>(rows.size(), not_a_number));
            it->second[k] = nv.value;
        }
    }
    for (const auto& [name, values] : columns) {
        const auto [unit, text] = unit_and_description(name, description);
        write_column(group, name, values, unit.c_str(), text.c_str());
    }
}

std::vector<std::vector<NamedValue>> read_named_columns(const H5::Group& group, std::size_t rows) {
    std::vector<std::vector<NamedValue>> result(rows);
    const hsize_t objects = group.getNumObjs();
    for (hsize_t i = 0; i < objects; ++i) {
        const std::string name = group.getObjnameByIdx(i);
        const std::vector<double> values = read_column<double>(group, name, rows);
        for (std::size_t k = 0; k < rows; ++k) {
            if (!std::isnan(values[k])) result[k].push_back({name, values[k]});
        }
    }
    return result;
}

template <class T>
using SummaryColumn = FieldColumn<T, SweepPointSummary>;

const std::vector<SummaryColumn<int>>& summary_int_columns() {
    static const std::vector<SummaryColumn<int>> columns{
        {"sweep_point", "1", "index of the sweep point",
         [](SweepPointSummary& s) -> int& { return s.sweep_point; }},
        {"realizations", "1", "realizations the statistics were computed from",
         [](SweepPointSummary& s) -> int& { return s.realizations; }},
        {"bootstrap_resamples", "1", "bootstrap resamples requested",
         [](SweepPointSummary& s) -> int& { return s.intervals.resamples; }},
        {"bootstrap_resamples_used", "1", "bootstrap resamples with a Weibull fit",
         [](SweepPointSummary& s) -> int& { return s.intervals.resamples_used; }},
    };
    return columns;
}

const std::vector<SummaryColumn<double>>& summary_double_columns() {
    static const std::vector<SummaryColumn<double>> columns{
        {"diameter_m", "m", "particle diameter d",
         [](SweepPointSummary& s) -> double& { return s.diameter_m; }},
        {"mean_crushing_strength_mpa", "MPa", "mean crushing strength",
         [](SweepPointSummary& s) -> double& { return s.mean_crushing_strength_mpa; }},
        {"sd_crushing_strength_mpa", "MPa", "standard deviation of the crushing strength",
         [](SweepPointSummary& s) -> double& { return s.sd_crushing_strength_mpa; }},
        {"lsq_weibull_modulus", "1", "Weibull modulus m, least squares (docs/model.md 5)",
         [](SweepPointSummary& s) -> double& { return s.lsq.weibull_modulus; }},
        {"lsq_characteristic_strength_mpa", "MPa", "characteristic strength sigma_c, least squares",
         [](SweepPointSummary& s) -> double& { return s.lsq.characteristic_strength; }},
        {"lsq_r_squared", "1", "R^2 of the least-squares Weibull plot",
         [](SweepPointSummary& s) -> double& { return s.lsq.r_squared; }},
        {"mle_weibull_modulus", "1", "Weibull modulus m, maximum likelihood",
         [](SweepPointSummary& s) -> double& { return s.mle.weibull_modulus; }},
        {"mle_characteristic_strength_mpa", "MPa", "characteristic strength, maximum likelihood",
         [](SweepPointSummary& s) -> double& { return s.mle.characteristic_strength; }},
        {"bootstrap_confidence", "1", "confidence level of the bootstrap intervals",
         [](SweepPointSummary& s) -> double& { return s.intervals.confidence; }},
        {"lsq_weibull_modulus_lower", "1", "bootstrap interval of the LSQ m, lower end",
         [](SweepPointSummary& s) -> double& { return s.intervals.lsq_weibull_modulus.lower; }},
        {"lsq_weibull_modulus_upper", "1", "bootstrap interval of the LSQ m, upper end",
         [](SweepPointSummary& s) -> double& { return s.intervals.lsq_weibull_modulus.upper; }},
        {"lsq_characteristic_strength_mpa_lower", "MPa", "bootstrap interval of the LSQ sigma_c",
         [](SweepPointSummary& s) -> double& {
             return s.intervals.lsq_characteristic_strength.lower;
         }},
        {"lsq_characteristic_strength_mpa_upper", "MPa", "bootstrap interval of the LSQ sigma_c",
         [](SweepPointSummary& s) -> double& {
             return s.intervals.lsq_characteristic_strength.upper;
         }},
        {"mle_weibull_modulus_lower", "1", "bootstrap interval of the MLE m, lower end",
         [](SweepPointSummary& s) -> double& { return s.intervals.mle_weibull_modulus.lower; }},
        {"mle_weibull_modulus_upper", "1", "bootstrap interval of the MLE m, upper end",
         [](SweepPointSummary& s) -> double& { return s.intervals.mle_weibull_modulus.upper; }},
        {"mle_characteristic_strength_mpa_lower", "MPa", "bootstrap interval of the MLE sigma_c",
         [](SweepPointSummary& s) -> double& {
             return s.intervals.mle_characteristic_strength.lower;
         }},
        {"mle_characteristic_strength_mpa_upper", "MPa", "bootstrap interval of the MLE sigma_c",
         [](SweepPointSummary& s) -> double& {
             return s.intervals.mle_characteristic_strength.upper;
         }},
    };
    return columns;
}

// Size-effect columns: the fit may be absent (size_effect_sizes = 0, the rest NaN).
struct SizeEffectColumn {
    const char* name;
    const char* unit;
    const char* description;
    double& (*field)(SizeEffectFit&);
};

const std::vector<SizeEffectColumn>& size_effect_columns() {
    static const std::vector<SizeEffectColumn> columns{
        {"size_effect_slope", "1", "slope b of ln sigma_c = a + b ln d",
         [](SizeEffectFit& f) -> double& { return f.slope; }},
        {"size_effect_intercept", "1", "intercept a of ln sigma_c = a + b ln d",
         [](SizeEffectFit& f) -> double& { return f.intercept; }},
        {"size_effect_slope_standard_error", "1", "standard error of b (NaN for 2 sizes)",
         [](SizeEffectFit& f) -> double& { return f.slope_standard_error; }},
        {"size_effect_slope_lower", "1", "t interval of b, lower end (NaN for 2 sizes)",
         [](SizeEffectFit& f) -> double& { return f.slope_interval.lower; }},
        {"size_effect_slope_upper", "1", "t interval of b, upper end (NaN for 2 sizes)",
         [](SizeEffectFit& f) -> double& { return f.slope_interval.upper; }},
        {"size_effect_confidence", "1", "confidence level of the t interval of b",
         [](SizeEffectFit& f) -> double& { return f.confidence; }},
        {"size_effect_r_squared", "1", "R^2 of the size-effect fit",
         [](SizeEffectFit& f) -> double& { return f.r_squared; }},
    };
    return columns;
}

void write_summary(const H5::Group& group, const std::vector<SweepPointSummary>& summaries,
                   const std::vector<NamedValue>& study_metrics) {
    auto& rows = const_cast<std::vector<SweepPointSummary>&>(summaries);  // read only
    write_scalar_attribute<std::int64_t>(group, "count", static_cast<std::int64_t>(rows.size()));
    for (const NamedValue& metric : study_metrics) {
        write_scalar_attribute<double>(group, dataset_name(metric.name), metric.value);
    }
    std::vector<std::string> labels;
    for (const auto& s : rows) labels.push_back(s.label);
    write_string_column(group, "label", labels, "label of the sweep point");
    for (const auto& column : summary_int_columns()) {
        std::vector<int> values;
        for (auto& s : rows) values.push_back(column.field(s));
        write_column(group, column.name, values, column.unit, column.description);
    }
    for (const auto& column : summary_double_columns()) {
        std::vector<double> values;
        for (auto& s : rows) values.push_back(column.field(s));
        write_column(group, column.name, values, column.unit, column.description);
    }
    std::vector<int> sizes, dof;
    for (const auto& s : rows) {
        sizes.push_back(s.size_effect ? s.size_effect->sizes : 0);
        dof.push_back(s.size_effect ? s.size_effect->degrees_of_freedom : 0);
    }
    write_column(group, "size_effect_sizes", sizes, "1", "particle sizes in the fit (0: none)");
    write_column(group, "size_effect_degrees_of_freedom", dof, "1", "sizes - 2");
    for (const auto& column : size_effect_columns()) {
        std::vector<double> values;
        for (auto& s : rows)
            values.push_back(s.size_effect ? column.field(*s.size_effect) : not_a_number);
        write_column(group, column.name, values, column.unit, column.description);
    }
    std::vector<std::vector<NamedValue>> coordinates, metrics;
    for (const auto& s : rows) {
        coordinates.push_back(s.coordinates);
        metrics.push_back(s.metrics);
    }
    write_named_columns(group.createGroup("coordinates"), coordinates, "sweep coordinate");
    write_named_columns(group.createGroup("metrics"), metrics, "per-sweep-point metric");
}

std::vector<SweepPointSummary> read_summary(const H5::Group& group,
                                            std::vector<NamedValue>& study_metrics) {
    const std::size_t n = row_count(group, "summary", "label");
    std::vector<SweepPointSummary> rows(n);
    const std::vector<std::string> labels = read_string_column(group, "label");
    if (labels.size() != n) throw std::runtime_error("summary label has the wrong length");
    for (std::size_t k = 0; k < n; ++k) rows[k].label = labels[k];
    for (const auto& column : summary_int_columns()) {
        const auto values = read_column<int>(group, column.name, n);
        for (std::size_t k = 0; k < n; ++k) column.field(rows[k]) = values[k];
    }
    for (const auto& column : summary_double_columns()) {
        const auto values = read_column<double>(group, column.name, n);
        for (std::size_t k = 0; k < n; ++k) column.field(rows[k]) = values[k];
    }
    const auto sizes = read_column<int>(group, "size_effect_sizes", n);
    const auto dof = read_column<int>(group, "size_effect_degrees_of_freedom", n);
    for (std::size_t k = 0; k < n; ++k) {
        rows[k].lsq.sample_size = rows[k].mle.sample_size = rows[k].realizations;
        rows[k].mle.r_squared = not_a_number;
        if (sizes[k] > 0) {
            rows[k].size_effect = SizeEffectFit{};
            rows[k].size_effect->sizes = sizes[k];
            rows[k].size_effect->degrees_of_freedom = dof[k];
        }
    }
    for (const auto& column : size_effect_columns()) {
        const auto values = read_column<double>(group, column.name, n);
        for (std::size_t k = 0; k < n; ++k) {
            if (rows[k].size_effect) column.field(*rows[k].size_effect) = values[k];
        }
    }
    const auto coordinates = read_named_columns(group.openGroup("coordinates"), n);
    const auto metrics = read_named_columns(group.openGroup("metrics"), n);
    for (std::size_t k = 0; k < n; ++k) {
        rows[k].coordinates = coordinates[k];
        rows[k].metrics = metrics[k];
    }
    const int attributes = group.getNumAttrs();
    for (int i = 0; i < attributes; ++i) {
        H5::Attribute attribute = group.openAttribute(static_cast<unsigned>(i));
        const std::string name = attribute.getName();
        if (name == "count") continue;
        double value = 0;
        attribute.read(H5::PredType::NATIVE_DOUBLE, &value);
        study_metrics.push_back({name, value});
    }
    return rows;
}

// ---- whole files ----
// HDF5's own flock of each file adds nothing to the rename protocol (nobody opens the .tmp but
// its writer; readers of <path> never see it change) and fails on file systems without flock
// (some cluster file systems), so it is off.
// Results files use the HDF5 1.10 format, which single-writer/multiple-reader (SWMR) appends
// need; h5py and every HDF5 since 1.10 read it.
// Writers also go without raw-data caches (uq/store/hdf5_file.hpp: a failed write must fail where
// it happens).
H5::FileAccPropList file_access(bool results_file = false, bool writing = false) {
    H5::FileAccPropList access;
    access.setFcloseDegree(H5F_CLOSE_STRONG);
    access.setFileLocking(false, true);
    if (results_file) access.setLibverBounds(H5F_LIBVER_V110, H5F_LIBVER_V110);
    if (writing) write_through(access);
    return access;
}

// Creates <path>, lets `fill` write into it, flushes and closes it: a failed write, flush or
// close throws, and the file id is released once (uq/store/hdf5_file.hpp).
template <class Fill>
void write_new_file(const std::filesystem::path& path, const H5::FileAccPropList& access,
                    const Fill& fill) {
    Hdf5FileOwner owner(H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, access.getId()),
                        path.string());
    {
        H5::H5File file(owner.id());
        fill(file);
        file.flush(H5F_SCOPE_LOCAL);
    }
    owner.close();
}

void create_field_draws(const H5::Group& group) {
    write_scalar_attribute<std::int64_t>(group, "count", 0);
    field_draw_columns().for_each([&](const auto& c) { create_field_column(group, c, kRowChunk); });
}

// Draws [at, at + draws.size()); the count as for the realizations.
void put_field_draws(const H5::Group& group, const std::vector<FieldDrawRecord>& draws,
                     hsize_t at) {
    field_draw_columns().for_each([&](const auto& c) { put_field_column(group, draws, c, at); });
}

void write_file(const std::filesystem::path& path, const ResultsFile& contents) {
    write_new_file(path, file_access(true, true), [&](H5::H5File& file) {
        write_scalar_attribute<int>(file, "schema_version", schema_version);
        write_string_dataset(file, "study_text", contents.study_text);
        write_string_dataset(file, "rftdem_version", contents.rftdem_version);
        write_string_column(file, "rftdem_versions", contents.rftdem_versions,
                            "rftdem versions that wrote into this file, in order of first use");
        {
            const RowCoordinates coordinates(contents.study_text);
            const H5::Group realizations = file.createGroup("realizations");
            create_realizations(realizations, coordinates);
            RealizationExtent extent;
            put_realizations(realizations, contents.records, coordinates, extent);
            update_scalar_attribute<std::int64_t>(realizations, "count",
                                                  static_cast<std::int64_t>(extent.rows));
        }
        if (!contents.summaries.empty() || !contents.study_metrics.empty()) {
            write_summary(file.createGroup("summary"), contents.summaries, contents.study_metrics);
        }
        const H5::Group draws = file.createGroup("field_draws");
        create_field_draws(draws);
        put_field_draws(draws, contents.field_draws, 0);
        update_scalar_attribute<std::int64_t>(
            draws, "count", static_cast<std::int64_t>(contents.field_draws.size()));
    });
}

// A file another process is appending to, or one whose writer was killed, is marked open for
// writing in its superblock; HDF5 then opens it only as a SWMR reader, which sees the state of
// its last completed append.
// The id is for an Hdf5FileOwner (uq/store/hdf5_file.hpp), negative if neither open succeeds;
// `marked` says the file is marked open for writing (only a SWMR reader could open it).
hid_t open_for_reading(const std::filesystem::path& path, bool& marked) {
    const H5::FileAccPropList access = file_access();
    const hid_t id = H5Fopen(path.c_str(), H5F_ACC_RDONLY, access.getId());
    marked = id < 0;
    if (id >= 0) return id;
    // A SWMR reader retries a metadata read whose checksum fails, since a writer may be midway
    // (100 times by default, minutes on a damaged file); a few suffice for a writer's flush.
    H5Pset_metadata_read_attempts(access.getId(), 8);
    return H5Fopen(path.c_str(), H5F_ACC_RDONLY | H5F_ACC_SWMR_READ, access.getId());
}

ResultsFile read_file(const std::filesystem::path& path) {
    bool marked = false;
    const Hdf5FileOwner owner(open_for_reading(path, marked), path.string());  // after `file`
    H5::H5File file(owner.id());
    if (!file.attrExists("schema_version") || !file.nameExists("study_text") ||
        !file.nameExists("realizations")) {
        throw std::runtime_error("not an rftdem results file");
    }
    const int version = read_scalar_attribute<int>(file, "schema_version");
    if (version > schema_version) {
        throw std::runtime_error("written with results schema " + std::to_string(version) +
                                 ", newer than this rftdem's " + std::to_string(schema_version));
    }
    ResultsFile contents;
    contents.marked_open_for_writing = marked;
    contents.study_text = read_string_dataset(file, "study_text");
    contents.rftdem_version = read_string_dataset(file, "rftdem_version");
    contents.rftdem_versions = read_string_column(file, "rftdem_versions");
    contents.records = read_realizations(file.openGroup("realizations"));
    if (file.nameExists("summary")) {
        contents.summaries = read_summary(file.openGroup("summary"), contents.study_metrics);
    }
    if (file.nameExists("field_draws")) {
        const H5::Group group = file.openGroup("field_draws");
        contents.field_draws.resize(row_count(group, "field draw", "realization"));
        field_draw_columns().for_each(
            [&](const auto& c) { read_field_column(group, contents.field_draws, c); });
    }
    file.close();
    // Rows appended during a run follow in the order they finished.
    const auto key = [](const auto& r) { return std::pair{r.sweep_point, r.realization}; };
    std::stable_sort(contents.records.begin(), contents.records.end(),
                     [&](const auto& a, const auto& b) { return key(a) < key(b); });
    std::stable_sort(contents.field_draws.begin(), contents.field_draws.end(),
                     [&](const auto& a, const auto& b) { return key(a) < key(b); });
    return contents;
}

// libhdf5 1.10 trusts a file's metadata beyond its checksums: some damaged files (a few flipped
// bits in an object header or a B-tree node) make it crash, or loop, inside the library. So a
// file is read first in a child process, which may die or be stopped in its place: a child
// killed by a signal or still reading after the time limit says the file is damaged, and the
// parent never touches it. A child that fails with an exception changes nothing: the parent's
// own read then reports that error in its words. Empty: readable (or the probe could not run).
std::string probe_damage(const std::filesystem::path& path) {
    std::error_code ec;
    const auto bytes = std::filesystem::file_size(path, ec);
    // generous: a healthy file is read at well over 20 MB/s
    const double limit_s = 60.0 + (ec ? 0.0 : static_cast<double>(bytes) / 20e6);
    std::fflush(nullptr);
    const pid_t child = ::fork();
    if (child < 0) return {};
    if (child == 0) {
        // What libhdf5 or the C library print as they die is not the user's message.
        if (const int null = ::open("/dev/null", O_WRONLY); null >= 0) {
            ::dup2(null, STDOUT_FILENO);
            ::dup2(null, STDERR_FILENO);
        }
        int code = 0;
        try {
            (void)read_file(path);
        } catch (...) {
            code = 3;
        }
        std::_Exit(code);
    }
    const auto start = std::chrono::steady_clock::now();
    int status = 0;
    while (true) {
        const pid_t done = ::waitpid(child, &status, WNOHANG);
        if (done == child) break;
        if (done < 0 && errno != EINTR) return {};
        if (std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() >
            limit_s) {
            ::kill(child, SIGKILL);
            ::waitpid(child, &status, 0);
            return "libhdf5 was still reading it after " + std::to_string(int(limit_s)) +
                   " s: the file is damaged";
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    if (WIFSIGNALED(status))
        return "reading it crashed libhdf5 (signal " + std::to_string(WTERMSIG(status)) +
               "): the file is damaged";
    return {};
}

// advice: what the user can do, after the reason (empty: nothing to add)
ResultsFile read_file_or_throw(const std::filesystem::path& path, const std::string& advice) {
    const std::string tail = advice.empty() ? std::string() : "; " + advice;
    if (const std::string damage = probe_damage(path); !damage.empty())
        throw std::runtime_error(path.string() + " is not a readable rftdem results file (" +
                                 damage + ")" + tail);
    try {
        return read_file(path);
    } catch (const H5::Exception& e) {
        throw hdf5_error(path, ("is not a readable rftdem results file" + tail).c_str(), e);
    } catch (const std::runtime_error& e) {
        throw std::runtime_error(path.string() + " is not a readable rftdem results file (" +
                                 e.what() + ")" + tail);
    }
}

void fsync_path(const std::filesystem::path& path, int flags) {
    const int fd = ::open(path.c_str(), flags | O_CLOEXEC);
    if (fd < 0) throw system_error("cannot open " + path.string() + " to sync it");
    const int rc = ::fsync(fd);
    ::close(fd);
    if (rc != 0) throw system_error("cannot sync " + path.string());
}

// The crash-safe commit: write <path>.tmp, fsync, rename over <path>, fsync the folder. So
// <path> is always either the previous complete file or the new one. Caller holds hdf5_mutex().
template <class Writer>
void commit_atomically(const std::filesystem::path& path, const Writer& write) {
    const std::filesystem::path temporary = path.string() + ".tmp";
    const auto discard = [&] {
        std::error_code ignored;
        std::filesystem::remove(temporary, ignored);
    };
    try {
        write(temporary);
        fsync_path(temporary, O_RDONLY);
    } catch (const H5::Exception& e) {
        discard();
        throw hdf5_error(temporary, "cannot write the results file", e);
    } catch (...) {
        discard();
        throw;
    }
    if (std::rename(temporary.c_str(), path.c_str()) != 0) {
        const std::runtime_error error =
            system_error("cannot rename " + temporary.string() + " to " + path.string());
        discard();
        throw error;
    }
    std::filesystem::path folder = path.parent_path();
    if (folder.empty()) folder = ".";
    fsync_path(folder, O_RDONLY | O_DIRECTORY);
}

// The keys two stored study texts (rftdem's full TOML, one `key = value` per line under its
// [section]; [[sweep]] tables numbered in order) give different values, for a message: at most
// four, "key: <stored> in the file, <new> here".
std::string study_differences(const std::string& stored, const std::string& wanted) {
    const auto entries = [](const std::string& text) {
        std::map<std::string, std::string> out;
        std::string section;
        int sweeps = 0;
        std::size_t at = 0;
        while (at < text.size()) {
            std::size_t end = text.find('\n', at);
            if (end == std::string::npos) end = text.size();
            std::string line = text.substr(at, end - at);
            at = end + 1;
            if (line.empty() || line[0] == '#') continue;
            if (line.rfind("[[", 0) == 0) {
                section =
                    line.substr(2, line.find("]]") - 2) + "[" + std::to_string(sweeps++) + "]";
                continue;
            }
            if (line[0] == '[') {
                section = line.substr(1, line.find(']') - 1);
                continue;
            }
            const std::size_t eq = line.find(" = ");
            if (eq == std::string::npos) continue;
            out[section + "." + line.substr(0, eq)] = line.substr(eq + 3);
        }
        return out;
    };
    const auto a = entries(stored), b = entries(wanted);
    std::vector<std::string> differences;
    const auto value = [](const std::map<std::string, std::string>& m, const std::string& k) {
        const auto it = m.find(k);
        return it == m.end() ? std::string("(absent)") : it->second;
    };
    std::set<std::string> keys;
    for (const auto& [k, v] : a) keys.insert(k);
    for (const auto& [k, v] : b) keys.insert(k);
    for (const auto& k : keys)
        if (value(a, k) != value(b, k))
            differences.push_back(k + ": " + value(a, k) + " in the file, " + value(b, k) +
                                  " here");
    if (differences.empty()) return "the same keys, written differently";
    std::string out = "it differs in ";
    for (std::size_t i = 0; i < differences.size() && i < 4; ++i)
        out += (i ? "; " : "") + differences[i];
    if (differences.size() > 4) out += "; and " + std::to_string(differences.size() - 4) + " more";
    return out;
}

bool record_key_less(const RealizationRecord& a, const RealizationRecord& b) {
    return std::tie(a.sweep_point, a.realization) < std::tie(b.sweep_point, b.realization);
}

}  // namespace

// The file open for appending in SWMR mode: HDF5 orders its metadata writes so that the file
// on disk is at every instant a consistent file (a reader, or a kill, sees the last completed
// flush), and the count attributes, written after the rows, say which rows are complete.
struct Appender {
    Hdf5FileOwner owner;  // declared first: released after the view and the groups
    H5::H5File file;
    H5::Group realizations, draws;
    RowCoordinates coordinates;
    RealizationExtent extent;
    hsize_t draw_count = 0;
    int fd = -1;

    Appender(const std::filesystem::path& path, const ResultsFile& contents)
        // Opened in SWMR mode at once (not opened, then switched): in between, the file would
        // be marked open for writing but not for SWMR, which no reader can open.
        : owner(H5Fopen(path.c_str(), H5F_ACC_RDWR | H5F_ACC_SWMR_WRITE,
                        file_access(true, true).getId()),
                path.string()),
          file(owner.id()),
          coordinates(contents.study_text) {
        realizations = file.openGroup("realizations");
        draws = file.openGroup("field_draws");
        extent.rows = contents.records.size();
        for (const auto& r : contents.records) {
            extent.curve_values += r.curve_displacement_m.size();
            extent.breaks += r.breaks.size();
        }
        draw_count = contents.field_draws.size();
        void* handle = nullptr;
        if (H5Fget_vfd_handle(file.getId(), H5P_DEFAULT, &handle) < 0 || handle == nullptr)
            throw H5::FileIException("H5Fget_vfd_handle", "no file descriptor to sync");
        fd = *static_cast<int*>(handle);
    }
    // Flushes HDF5's caches (in SWMR order) and the kernel's.
    void sync(const std::filesystem::path& path) {
        file.flush(H5F_SCOPE_LOCAL);
        if (::fsync(fd) != 0) throw system_error("cannot sync " + path.string());
    }
    // The commit of an append: its rows durable first, then the count that admits them, then
    // that. HDF5 orders the metadata of one object in SWMR mode, not of several, so without the
    // first sync the count could reach the disk before a dataset's new extent.
    void commit_count(const std::filesystem::path& path, const H5::Group& group,
                      std::int64_t count) {
        sync(path);
        update_scalar_attribute<std::int64_t>(group, "count", count);
        sync(path);
    }
};

struct ResultsStore::Impl {
    std::filesystem::path path;
    int lock_fd = -1;
    ResultsFile contents;
    std::unique_ptr<Appender> appender;  // while appending in place
    mutable std::mutex mutex;

    ~Impl() {
        // Only a store that has appended holds an appender; one that open() gives up on is
        // destroyed under hdf5_mutex(), which must not be taken twice.
        if (appender) {
            std::lock_guard hdf5_lock(hdf5_mutex());
            try {
                appender.reset();  // closes the file cleanly (its superblock mark is cleared)
            } catch (...) {
            }
        }
        if (lock_fd >= 0) {
            // Removed while still held, then released: a process that opened the old file in
            // between finds, once it holds that lock, that the path names another file or none,
            // and starts over (open()), so two writers never hold "the" lock at once.
            ::unlink((path.string() + ".lock").c_str());
            ::close(lock_fd);  // releases the flock, after the file is closed
        }
    }

    std::filesystem::path temporary_path() const { return path.string() + ".tmp"; }

    // The whole file, rewritten by the rename protocol. Caller holds hdf5_mutex().
    void commit() {
        appender.reset();
        commit_atomically(path,
                          [this](const std::filesystem::path& t) { write_file(t, contents); });
    }

    // Appends go in place from here on: one rewrite (which also drops the summaries and the
    // study metrics, since new rows make them stale, and compacts whatever a killed writer
    // left), then SWMR mode. The running total of the invocations' wall time stays: it is still
    // what the rows before cost, and a writer killed before its summaries leaves it for the next.
    // Caller holds hdf5_mutex().
    Appender& appending() {
        if (appender) return *appender;
        contents.summaries.clear();
        std::erase_if(contents.study_metrics, [](const NamedValue& m) {
            return m.name != metric::run_total_wall_seconds.name;
        });
        commit();
        try {
            appender = std::make_unique<Appender>(path, contents);
        } catch (const H5::Exception& e) {
            throw hdf5_error(path, "cannot open the results file for appending", e);
        }
        return *appender;
    }

    // Runs one in-place append. On failure the file keeps its previous count (the partial rows
    // past it are not part of the file) and the appender is dropped: the next append starts
    // from a rewrite of what memory holds. Caller holds hdf5_mutex().
    template <class Write>
    void append_in_place(const Write& write) {
        Appender& a = appending();
        try {
            write(a);
        } catch (const H5::Exception& e) {
            drop_appender();
            throw hdf5_error(path, "cannot append to the results file", e);
        } catch (...) {
            drop_appender();
            throw;
        }
    }
    void drop_appender() {
        try {
            appender.reset();
        } catch (...) {
            appender.release();  // a file HDF5 cannot close is left to the process exit
        }
    }

    std::vector<RealizationRecord>::const_iterator find(int sweep_point, int realization) const {
        RealizationRecord key;
        key.sweep_point = sweep_point;
        key.realization = realization;
        return std::lower_bound(contents.records.begin(), contents.records.end(), key,
                                record_key_less);
    }
};

ResultsStore::ResultsStore(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
ResultsStore::ResultsStore(ResultsStore&&) noexcept = default;
ResultsStore& ResultsStore::operator=(ResultsStore&&) noexcept = default;
ResultsStore::~ResultsStore() = default;

ResultsStore ResultsStore::open(const std::filesystem::path& path, const std::string& study_text,
                                const std::string& rftdem_version, const SameStudy& same_study) {
    std::lock_guard hdf5_lock(hdf5_mutex());
    H5::Exception::dontPrint();
    auto impl = std::make_unique<Impl>();
    impl->path = path;
    // Refuse what can be refused before anything is created beside the target: a folder, a
    // device or other special file (the rename would replace it), a file that is not a
    // results file or holds another study.
    std::error_code ec;
    const auto status = std::filesystem::status(path, ec);
    const bool exists = std::filesystem::exists(status);
    if (exists && !std::filesystem::is_regular_file(status))
        throw InputError(path.string() +
                         " is not a regular file (a folder, device or special file); give the "
                         "path of a results file");
    auto check_existing = [&]() {
        ResultsFile existing;
        try {
            existing = read_file_or_throw(path, "use another output path or delete it");
        } catch (const std::runtime_error& e) {
            throw InputError(e.what());
        }
        if (existing.study_text != study_text && !(same_study && same_study(existing.study_text)))
            throw InputError(path.string() + " holds results of a different study (" +
                             study_differences(existing.study_text, study_text) +
                             "); use another output path or delete it");
        return existing;
    };
    if (exists) check_existing();
    check_output_path(path, "results file");

    const std::filesystem::path lock_path = path.string() + ".lock";
    const bool lock_existed = std::filesystem::exists(lock_path, ec);
    for (int attempt = 0;; ++attempt) {
        impl->lock_fd = ::open(lock_path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
        if (impl->lock_fd < 0)
            throw InputError("cannot create the lock file " + lock_path.string() + ": " +
                             std::strerror(errno));
        // Only "held by someone else" refuses; a file system without flock (ENOLCK,
        // EOPNOTSUPP) runs unguarded rather than not at all.
        if (::flock(impl->lock_fd, LOCK_EX | LOCK_NB) != 0) {
            if (errno == EWOULDBLOCK) {
                ::close(impl->lock_fd);  // not ours to remove (~Impl): its holder's
                impl->lock_fd = -1;
                throw InputError(path.string() +
                                 " is being written by another rftdem process (it holds " +
                                 lock_path.string() + "); wait for it or use another output path");
            }
            break;
        }
        // The lock file is removed by its holder at the end (~Impl): the lock counts only if
        // the path still names the file locked.
        struct stat held {
        }, named{};
        if (::fstat(impl->lock_fd, &held) == 0 && ::stat(lock_path.c_str(), &named) == 0 &&
            held.st_dev == named.st_dev && held.st_ino == named.st_ino)
            break;
        ::close(impl->lock_fd);
        impl->lock_fd = -1;
        if (attempt >= 100)
            throw InputError("cannot hold the lock file " + lock_path.string() +
                             ": it keeps being replaced");
    }
    // From here a refusal removes the lock file if this call created it.
    auto refuse = [&](const InputError& e) {
        if (!lock_existed) std::filesystem::remove(lock_path, ec);
        throw e;
    };

    if (std::filesystem::exists(path)) {
        ResultsFile existing;
        try {
            existing = check_existing();  // again, now that the lock is held
        } catch (const InputError& e) {
            refuse(e);
        }
        impl->contents = std::move(existing);
        std::error_code ignored;  // a stale <path>.tmp of a killed run; we hold the lock
        std::filesystem::remove(impl->temporary_path(), ignored);
        auto& versions = impl->contents.rftdem_versions;
        bool changed = false;
        if (std::find(versions.begin(), versions.end(), rftdem_version) == versions.end()) {
            versions.push_back(rftdem_version);
            changed = true;
        }
        if (impl->contents.study_text != study_text) {
            // The same study in other words (see SameStudy): the file takes the new text.
            impl->contents.study_text = study_text;
            impl->contents.summaries.clear();  // they summarised the old text's runs
            changed = true;
        }
        if (changed) impl->commit();
    } else {
        impl->contents.study_text = study_text;
        impl->contents.rftdem_version = rftdem_version;
        impl->contents.rftdem_versions = {rftdem_version};
        impl->commit();
    }
    return ResultsStore(std::move(impl));
}

ResultsFile ResultsStore::read(const std::filesystem::path& path) {
    std::lock_guard hdf5_lock(hdf5_mutex());
    H5::Exception::dontPrint();
    std::error_code ec;
    const auto status = std::filesystem::status(path, ec);
    if (!std::filesystem::exists(status)) {
        throw std::runtime_error(path.string() + ": no such results file");
    }
    // a FIFO would block the open forever, a device or a folder is no results file
    if (!std::filesystem::is_regular_file(status))
        throw std::runtime_error(path.string() +
                                 " is not a regular file (a folder, FIFO, device or other "
                                 "special file), so it is no results file");
    return read_file_or_throw(path, "");
}

bool ResultsStore::has(int sweep_point, int realization) const {
    std::lock_guard lock(impl_->mutex);
    const auto it = impl_->find(sweep_point, realization);
    return it != impl_->contents.records.end() && it->sweep_point == sweep_point &&
           it->realization == realization;
}

std::size_t ResultsStore::size() const {
    std::lock_guard lock(impl_->mutex);
    return impl_->contents.records.size();
}

void ResultsStore::append(const RealizationRecord& record) { append(std::vector{record}); }

void ResultsStore::append(const std::vector<RealizationRecord>& batch) {
    if (batch.empty()) return;
    for (const auto& record : batch)
        if (record.curve_displacement_m.size() != record.curve_force_n.size())
            throw std::invalid_argument("ResultsStore::append: curve of " +
                                        std::to_string(record.curve_displacement_m.size()) +
                                        " displacements but " +
                                        std::to_string(record.curve_force_n.size()) + " forces");
    std::lock_guard hdf5_lock(hdf5_mutex());
    std::lock_guard lock(impl_->mutex);
    auto& records = impl_->contents.records;
    auto stored = [&](int sweep_point, int realization) {
        const auto it = impl_->find(sweep_point, realization);
        return it != records.end() && it->sweep_point == sweep_point &&
               it->realization == realization;
    };
    for (std::size_t i = 0; i < batch.size(); ++i) {
        const auto& record = batch[i];
        bool twice = stored(record.sweep_point, record.realization);
        for (std::size_t j = 0; j < i && !twice; ++j)
            twice = batch[j].sweep_point == record.sweep_point &&
                    batch[j].realization == record.realization;
        if (twice)
            throw std::invalid_argument("ResultsStore::append: sweep point " +
                                        std::to_string(record.sweep_point) + ", realization " +
                                        std::to_string(record.realization) + " is already stored");
    }
    impl_->appending();  // before the records join memory: a first append rewrites the file
    for (const auto& record : batch)
        records.insert(impl_->find(record.sweep_point, record.realization), record);
    try {
        // One commit for the whole batch: its rows, then the count that admits them all.
        impl_->append_in_place([&](Appender& a) {
            put_realizations(a.realizations, batch, a.coordinates, a.extent);
            a.commit_count(impl_->path, a.realizations, static_cast<std::int64_t>(a.extent.rows));
        });
    } catch (...) {
        for (const auto& record : batch)
            records.erase(impl_->find(record.sweep_point, record.realization));
        throw;
    }
}

void ResultsStore::append_field_draws(const std::vector<FieldDrawRecord>& draws) {
    if (draws.empty()) return;
    std::lock_guard hdf5_lock(hdf5_mutex());
    std::lock_guard lock(impl_->mutex);
    auto& all = impl_->contents.field_draws;
    const auto key = [](const FieldDrawRecord& d) {
        return std::pair{d.sweep_point, d.realization};
    };
    auto merged = all;
    merged.insert(merged.end(), draws.begin(), draws.end());
    std::stable_sort(merged.begin(), merged.end(),
                     [&](const auto& a, const auto& b) { return key(a) < key(b); });
    if (std::adjacent_find(merged.begin(), merged.end(), [&](const auto& a, const auto& b) {
            return key(a) == key(b);
        }) != merged.end())
        throw std::invalid_argument(
            "ResultsStore::append_field_draws: a (sweep point, realization) is already stored");
    impl_->appending();
    std::swap(all, merged);
    try {
        impl_->append_in_place([&](Appender& a) {
            put_field_draws(a.draws, draws, a.draw_count);
            a.draw_count += draws.size();
            a.commit_count(impl_->path, a.draws, static_cast<std::int64_t>(a.draw_count));
        });
    } catch (...) {
        std::swap(all, merged);
        throw;
    }
}

std::vector<FieldDrawRecord> ResultsStore::field_draws() const {
    std::lock_guard lock(impl_->mutex);
    return impl_->contents.field_draws;
}

std::vector<RealizationRecord> ResultsStore::records() const {
    std::lock_guard lock(impl_->mutex);
    return impl_->contents.records;
}

void ResultsStore::write_summaries(const std::vector<SweepPointSummary>& summaries,
                                   const std::vector<NamedValue>& study_metrics) {
    for (const auto& s : summaries) {
        for (const auto& nv : s.coordinates) dataset_name(nv.name);  // throws on an empty name
        for (const auto& nv : s.metrics) dataset_name(nv.name);
    }
    for (const auto& nv : study_metrics) {
        if (dataset_name(nv.name) == "count") {
            throw std::invalid_argument("ResultsStore: \"count\" is reserved in /summary");
        }
    }
    std::lock_guard hdf5_lock(hdf5_mutex());
    std::lock_guard lock(impl_->mutex);
    auto saved_summaries = std::move(impl_->contents.summaries);
    auto saved_metrics = std::move(impl_->contents.study_metrics);
    impl_->contents.summaries = summaries;
    impl_->contents.study_metrics = study_metrics;
    try {
        impl_->commit();
    } catch (...) {
        impl_->contents.summaries = std::move(saved_summaries);
        impl_->contents.study_metrics = std::move(saved_metrics);
        throw;
    }
}

std::vector<SweepPointSummary> ResultsStore::summaries() const {
    std::lock_guard lock(impl_->mutex);
    return impl_->contents.summaries;
}

std::vector<NamedValue> ResultsStore::study_metrics() const {
    std::lock_guard lock(impl_->mutex);
    return impl_->contents.study_metrics;
}

std::string ResultsStore::study_text() const {
    std::lock_guard lock(impl_->mutex);
    return impl_->contents.study_text;
}

std::string ResultsStore::rftdem_version() const {
    std::lock_guard lock(impl_->mutex);
    return impl_->contents.rftdem_version;
}

const std::filesystem::path& ResultsStore::path() const { return impl_->path; }

}  // namespace rftdem::uq

namespace rftdem::uq {

void write_table_file(const std::filesystem::path& path, const TableFile& table) {
    for (const auto& c : table.columns)
        if (c.values.size() != table.rows())
            throw std::invalid_argument("write_table_file: column " + c.name + " has " +
                                        std::to_string(c.values.size()) + " rows, the first has " +
                                        std::to_string(table.rows()));
    std::lock_guard hdf5_lock(hdf5_mutex());
    H5::Exception::dontPrint();
    if (!path.parent_path().empty()) std::filesystem::create_directories(path.parent_path());
    commit_atomically(path, [&](const std::filesystem::path& t) {
        write_new_file(t, file_access(false, true), [&](H5::H5File& file) {
            write_scalar_attribute<int>(file, "schema_version", schema_version);
            write_string_attribute(file, "kind", table.kind);
            write_string_dataset(file, "study_text", table.study_text);
            write_string_dataset(file, "rftdem_version", table.rftdem_version);
            H5::Group group = file.createGroup(table.group);
            write_scalar_attribute<std::int64_t>(group, "count",
                                                 static_cast<std::int64_t>(table.rows()));
            for (const auto& [name, value] : table.attributes)
                write_string_attribute(group, name.c_str(), value);
            for (const auto& c : table.columns)
                write_column(group, dataset_name(c.name), c.values, c.unit.c_str(),
                             c.description.c_str());
        });
    });
}

TableFile read_table_file(const std::filesystem::path& path, const std::string& group_name) {
    std::lock_guard hdf5_lock(hdf5_mutex());
    H5::Exception::dontPrint();
    try {
        const Hdf5FileOwner owner(H5Fopen(path.c_str(), H5F_ACC_RDONLY, file_access().getId()),
                                  path.string());
        H5::H5File file(owner.id());
        if (!file.attrExists("kind") || !file.nameExists(group_name))
            throw std::runtime_error(path.string() + " holds no table '" + group_name + "'");
        TableFile table;
        table.group = group_name;
        H5::Attribute kind = file.openAttribute("kind");
        kind.read(kind.getStrType(), table.kind);
        table.study_text = read_string_dataset(file, "study_text");
        table.rftdem_version = read_string_dataset(file, "rftdem_version");
        H5::Group group = file.openGroup(group_name);
        for (int i = 0; i < group.getNumAttrs(); ++i) {
            H5::Attribute a = group.openAttribute(static_cast<unsigned>(i));
            if (a.getTypeClass() != H5T_STRING) continue;
            std::string value;
            a.read(a.getStrType(), value);
            table.attributes.emplace_back(a.getName(), value);
        }
        for (hsize_t i = 0; i < group.getNumObjs(); ++i) {
            TableColumn c;
            c.name = group.getObjnameByIdx(i);
            H5::DataSet d = group.openDataSet(c.name);
            auto text = [&](const char* name) {
                std::string v;
                if (d.attrExists(name)) {
                    H5::Attribute a = d.openAttribute(name);
                    a.read(a.getStrType(), v);
                }
                return v;
            };
            c.unit = text("unit");
            c.description = text("description");
            c.values = read_column<double>(group, c.name, std::numeric_limits<std::size_t>::max());
            table.columns.push_back(std::move(c));
        }
        return table;
    } catch (const H5::Exception& e) {
        throw hdf5_error(path, "is not a readable rftdem table file", e);
    }
}

}  // namespace rftdem::uq
