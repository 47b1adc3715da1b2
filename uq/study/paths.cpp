#include "uq/study/paths.hpp"

#include <fmt/format.h>

#include <fstream>
#include <sstream>

#include "uq/study/study.hpp"

namespace rftdem::uq {

void check_output_path(const std::filesystem::path& path, const std::string& what) {
    std::error_code ec;
    const auto link = std::filesystem::symlink_status(path, ec);
    if (std::filesystem::is_symlink(link))
        throw InputError(fmt::format(
            "{}: the {} is a symbolic link; give the path of the file itself (rftdem writes "
            "nothing through a link)",
            path.string(), what));
    if (std::filesystem::exists(link) && !std::filesystem::is_regular_file(link))
        throw InputError(fmt::format(
            "{}: the {} exists and is not a regular file (a folder, device, FIFO or other "
            "special file); give another path",
            path.string(), what));
    const auto folder =
        path.parent_path().empty() ? std::filesystem::path(".") : path.parent_path();
    if (!std::filesystem::is_directory(folder, ec))
        throw InputError(
            fmt::format("{}: the folder of the {} ({}) does not exist; create it "
                        "first",
                        path.string(), what, folder.string()));
}

std::string read_text_file(const std::filesystem::path& path, std::uintmax_t max_bytes,
                           const std::string& what) {
    std::error_code ec;
    const auto status = std::filesystem::status(path, ec);
    if (!std::filesystem::exists(status))
        throw InputError(fmt::format("{}: {} not found", path.string(), what));
    if (std::filesystem::is_directory(status))
        throw InputError(fmt::format("{}: is a folder, not a {}", path.string(), what));
    if (!std::filesystem::is_regular_file(status))
        throw InputError(fmt::format(
            "{}: is not a regular file (a FIFO, device or other special file), so it is no {}",
            path.string(), what));
    const auto size = std::filesystem::file_size(path, ec);
    if (ec) throw InputError(fmt::format("{}: cannot be read ({})", path.string(), ec.message()));
    if (size > max_bytes)
        throw InputError(fmt::format("{}: {} bytes, more than the {} bytes a {} may have",
                                     path.string(), size, max_bytes, what));
    std::ifstream in(path, std::ios::binary);
    if (!in) throw InputError(fmt::format("{}: cannot be read", path.string()));
    std::ostringstream ss;
    ss << in.rdbuf();
    return ss.str();
}

}  // namespace rftdem::uq
