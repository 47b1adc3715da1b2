// Console output for long runs: a one-line progress display on a terminal, plain
// lines (rate-limited) when stdout is a pipe or a CI log; --quiet and --verbose levels.
#pragma once

#include <chrono>
#include <mutex>
#include <string>

namespace rftdem::uq {

class Console {
  public:
    enum class Level { quiet, normal, verbose };

    explicit Console(Level level = Level::normal);

    void info(const std::string& line);    // normal and verbose
    void detail(const std::string& line);  // verbose only
    void warn(const std::string& line);    // always, to stderr
    // A progress line: redrawn in place on a terminal, printed at most every
    // `plain_interval` seconds otherwise. `final` forces it out and ends the line.
    void progress(const std::string& line, bool final = false);

    Level level() const { return level_; }
    bool is_terminal() const { return tty_; }
    double plain_interval_seconds = 10.0;

  private:
    void end_progress_line();
    Level level_;
    bool tty_;
    bool progress_open_ = false;
    std::chrono::steady_clock::time_point last_plain_{};
    std::mutex mutex_;
};

}  // namespace rftdem::uq
