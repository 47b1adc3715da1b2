#pragma once
// The checks every path rftdem reads or writes goes through first: the kind of file (a regular
// file where a file is meant, never through a symbolic link or over a device), the folder it
// goes in, and a bound on what is read.
#include <cstdint>
#include <filesystem>
#include <string>

namespace rftdem::uq {

// Largest study file read (a study is a few kB; anything larger is not one).
inline constexpr std::uintmax_t kMaxStudyFileBytes = 1 << 20;

// An output about to be written: where it exists it must be a regular file and not a symbolic
// link, and its folder must exist (rftdem creates no folder the user did not name). Throws
// InputError "<path>: <what> ..." naming the problem.
void check_output_path(const std::filesystem::path& path, const std::string& what);

// The text of a small input file: a regular file (not a folder, FIFO or device, which could
// block or never end) of at most max_bytes. Throws InputError naming the path and the limit.
std::string read_text_file(const std::filesystem::path& path, std::uintmax_t max_bytes,
                           const std::string& what);

}  // namespace rftdem::uq
