#pragma once
// A file of groups, attributes and datasets written once, front to back (the field file of
// `rftdem field`), without HDF5's headers: they stay in results_layout.cpp. Datasets carry
// "unit" and "description" attributes; strings are variable-length UTF-8 (h5py reads str).
#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace rftdem::uq {

// What HDF5 reported when a write, flush or close failed (a full or read-only disk).
class Hdf5WriteError : public std::runtime_error {
  public:
    using std::runtime_error::runtime_error;
};

class Hdf5Writer {
  public:
    // Creates `path` (truncating it), without raw-data caches: a failed write fails where it is
    // made. Throws Hdf5WriteError.
    explicit Hdf5Writer(const std::filesystem::path& path);
    Hdf5Writer(const Hdf5Writer&) = delete;
    Hdf5Writer& operator=(const Hdf5Writer&) = delete;
    ~Hdf5Writer();  // a writer not closed is closed quietly

    // Objects are named by absolute path ("/" the root, "/cube", "/particles/d0").
    void group(const std::string& path);
    void attribute(const std::string& object, const std::string& name, const std::string& value);
    void attribute(const std::string& object, const std::string& name, double value);
    void attribute(const std::string& object, const std::string& name, std::int64_t value);
    // float64 [rows, values / rows] for rows > 1, else float64 [values].
    void dataset(const std::string& group, const std::string& name,
                 const std::vector<double>& values, const std::string& unit,
                 const std::string& description, std::size_t rows = 1);
    // int32 [values].
    void dataset(const std::string& group, const std::string& name, const std::vector<int>& values,
                 const std::string& unit, const std::string& description);
    // Flushes and closes the file; throws Hdf5WriteError.
    void close();

  private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

// The string attribute `name` of the root of `path`, or nullopt when the file is not HDF5, cannot
// be opened, or has no such attribute.
std::optional<std::string> root_string_attribute(const std::filesystem::path& path,
                                                 const std::string& name);

}  // namespace rftdem::uq
