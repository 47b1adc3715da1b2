#pragma once
// Internal to uq/store/: the HDF5 vocabulary of the results file (column types, attributes,
// string datasets, columns, growing datasets, file access) and the layout functions of
// results_layout.cpp, shared by the two translation units that see HDF5: results_layout.cpp
// (what a results file holds, written whole or read, and the files written once) and
// results_store.cpp (the store that appends to it). Included by those two only.
#include <H5Cpp.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <limits>
#include <map>
#include <mutex>
#include <set>
#include <stdexcept>
#include <string>
#include <tuple>
#include <type_traits>
#include <vector>

#include "uq/store/file_checks.hpp"
#include "uq/store/hdf5_file.hpp"
#include "uq/store/record.hpp"
#include "uq/store/results_store.hpp"
#include "uq/store/row_coordinates.hpp"

namespace rftdem::uq::store_detail {

inline constexpr int schema_version = 1;
inline constexpr double not_a_number = std::numeric_limits<double>::quiet_NaN();

// One lock for every HDF5 call in the process: the Debian HDF5 build is not thread-safe.
inline std::mutex& hdf5_mutex() {
    static std::mutex mutex;
    return mutex;
}

inline std::runtime_error hdf5_error(const std::filesystem::path& path, const char* what,
                                     const H5::Exception& e) {
    return std::runtime_error(path.string() + ": " + what + " (HDF5: " + e.getFuncName() + ": " +
                              e.getDetailMsg() + ")");
}

inline std::runtime_error system_error(const std::string& what) {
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

inline H5::StrType string_type() {
    H5::StrType type(H5::PredType::C_S1, H5T_VARIABLE);
    type.setCset(H5T_CSET_UTF8);
    return type;
}

// Variable-length strings pass through HDF5's type-conversion buffer, 1 MiB by default and
// zeroed on every write or read: that dominated the cost of a commit (40 ms of 45). The
// strings here are short, so a 4 KiB buffer does (HDF5 strip-mines larger selections).
inline const H5::DSetMemXferPropList& string_transfer() {
    static const H5::DSetMemXferPropList transfer = [] {
        H5::DSetMemXferPropList list;
        list.setBuffer(4096, nullptr, nullptr);
        return list;
    }();
    return transfer;
}

inline void write_string_attribute(const H5::H5Object& object, const char* name,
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

inline void write_string_dataset(const H5::Group& group, const char* name,
                                 const std::string& value) {
    const H5::StrType type = string_type();
    H5::DataSet dataset = group.createDataSet(name, type, H5::DataSpace(H5S_SCALAR));
    dataset.write(value, type, H5::DataSpace::ALL, H5::DataSpace::ALL, string_transfer());
}

inline std::string read_string_dataset(const H5::Group& group, const char* name) {
    std::string value;
    H5::DataSet dataset = group.openDataSet(name);
    dataset.read(value, string_type(), H5::DataSpace::ALL, H5::DataSpace::ALL, string_transfer());
    return value;
}

inline void write_string_column(const H5::Group& group, const char* name,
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

inline hsize_t rank_one_length(const H5::DataSet& dataset, const std::string& name) {
    const H5::DataSpace space = dataset.getSpace();
    if (space.getSimpleExtentNdims() != 1) {
        throw std::runtime_error("dataset " + name + " is not one-dimensional");
    }
    hsize_t length = 0;
    space.getSimpleExtentDims(&length);
    return length;
}

inline std::vector<std::string> read_string_column(const H5::Group& group, const char* name) {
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
inline std::vector<std::uint64_t> read_offsets(const H5::Group& group, const char* name,
                                               std::size_t rows, std::size_t total) {
    const auto offsets = read_column<std::uint64_t>(group, name, rows + 1);
    if (offsets.front() != 0 || offsets.back() > total ||
        !std::is_sorted(offsets.begin(), offsets.end()))
        throw std::runtime_error(std::string(name) + " do not index their datasets");
    return offsets;
}

// What the growing datasets of /realizations hold: rows, curve points and breaks.
struct RealizationExtent {
    hsize_t rows = 0, curve_values = 0, breaks = 0;
};

// ---- whole files ----
// HDF5's own flock of each file adds nothing to the rename protocol (nobody opens the .tmp but
// its writer; readers of <path> never see it change) and fails on file systems without flock
// (some cluster file systems), so it is off.
// Results files use the HDF5 1.10 format, which single-writer/multiple-reader (SWMR) appends
// need; h5py and every HDF5 since 1.10 read it.
// Writers also go without raw-data caches (uq/store/hdf5_file.hpp: a failed write must fail where
// it happens).
inline H5::FileAccPropList file_access(bool results_file = false, bool writing = false) {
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

// ---- the layout (results_layout.cpp) ----
void create_realizations(const H5::Group& group, const RowCoordinates& coordinates);
// Rows [extent.rows, extent.rows + rows.size()) with their curves and breaks; extent grows.
void put_realizations(const H5::Group& group, const std::vector<RealizationRecord>& rows,
                      const RowCoordinates& coordinates, RealizationExtent& extent);
std::vector<RealizationRecord> read_realizations(const H5::Group& group);
// The rows a group's count admits, checked against its column's length.
std::size_t row_count(const H5::Group& group, const char* what, const char* column);
void write_summary(const H5::Group& group, const std::vector<SweepPointSummary>& summaries,
                   const std::vector<NamedValue>& study_metrics);
std::vector<SweepPointSummary> read_summary(const H5::Group& group,
                                            std::vector<NamedValue>& study_metrics);
void create_field_draws(const H5::Group& group);
void put_field_draws(const H5::Group& group, const std::vector<FieldDrawRecord>& draws, hsize_t at);
// A whole results file, written to `path` (the caller renames it into place).
void write_file(const std::filesystem::path& path, const ResultsFile& contents);
// The same behind the damage probe, every failure as one std::runtime_error naming the file;
// `advice`: what the user can do, after the reason (empty: nothing to add).
ResultsFile read_file_or_throw(const std::filesystem::path& path, const std::string& advice);

}  // namespace rftdem::uq::store_detail
