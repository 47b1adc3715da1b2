#pragma once
// A fresh folder per test case (unique per process and case), removed at the end.
#include <unistd.h>

#include <filesystem>
#include <string>
#include <system_error>

namespace rftdem::uq::testing {

struct ScratchFolder {
    std::filesystem::path path;
    explicit ScratchFolder(const std::string& prefix = "rftdem_test") {
        static int counter = 0;
        path = std::filesystem::temp_directory_path() /
               (prefix + "_" + std::to_string(::getpid()) + "_" + std::to_string(counter++));
        std::filesystem::remove_all(path);
        std::filesystem::create_directories(path);
    }
    ~ScratchFolder() {
        std::error_code ignored;
        std::filesystem::remove_all(path, ignored);
    }
    ScratchFolder(const ScratchFolder&) = delete;
    ScratchFolder& operator=(const ScratchFolder&) = delete;
};

}  // namespace rftdem::uq::testing
