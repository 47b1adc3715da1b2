#pragma once
// Internal to uq/store/: the checks a results file passes before the store opens it, without
// HDF5's headers: whether reading it would crash or hang libhdf5, and how two stored study texts
// differ.
#include <filesystem>
#include <string>

#include "uq/store/results_store.hpp"

namespace rftdem::uq::store_detail {

// Reads the file in a child process first; empty: readable (or the probe could not run), else
// why it is damaged.
std::string probe_damage(const std::filesystem::path& path);
// The keys two stored study texts give different values, for a message (at most four).
std::string study_differences(const std::string& stored, const std::string& wanted);
// Reads a results file (results_layout.cpp); throws std::runtime_error or H5::Exception for
// one that is not readable.
ResultsFile read_file(const std::filesystem::path& path);

}  // namespace rftdem::uq::store_detail
