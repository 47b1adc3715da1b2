#include "uq/run/console.hpp"

#include <unistd.h>

#include <cstdio>

namespace rftdem::uq {

Console::Console(Level level) : level_(level), tty_(isatty(fileno(stdout)) != 0) {}

void Console::end_progress_line() {
    if (progress_open_) {
        std::fputs("\n", stdout);
        progress_open_ = false;
    }
}

void Console::info(const std::string& line) {
    if (level_ == Level::quiet) return;
    std::lock_guard lock(mutex_);
    end_progress_line();
    std::fprintf(stdout, "%s\n", line.c_str());
    std::fflush(stdout);
}

void Console::detail(const std::string& line) {
    if (level_ != Level::verbose) return;
    std::lock_guard lock(mutex_);
    end_progress_line();
    std::fprintf(stdout, "  %s\n", line.c_str());
    std::fflush(stdout);
}

void Console::warn(const std::string& line) {
    std::lock_guard lock(mutex_);
    end_progress_line();
    std::fflush(stdout);
    std::fprintf(stderr, "warning: %s\n", line.c_str());
    std::fflush(stderr);
}

void Console::progress(const std::string& line, bool final) {
    if (level_ == Level::quiet) return;
    std::lock_guard lock(mutex_);
    if (tty_) {
        std::fprintf(stdout, "\r\033[K%s", line.c_str());
        progress_open_ = true;
        if (final) end_progress_line();
        std::fflush(stdout);
        return;
    }
    const auto now = std::chrono::steady_clock::now();
    const double since = std::chrono::duration<double>(now - last_plain_).count();
    if (final || since >= plain_interval_seconds) {
        std::fprintf(stdout, "%s\n", line.c_str());
        std::fflush(stdout);
        last_plain_ = now;
    }
}

}  // namespace rftdem::uq
