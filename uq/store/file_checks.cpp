// The checks a results file passes before the store opens it (file_checks.hpp).
#include "uq/store/file_checks.hpp"

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <set>
#include <thread>
#include <vector>

namespace rftdem::uq::store_detail {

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

}  // namespace rftdem::uq::store_detail
