// The subcommands of `rftdem`, one function each (app/commands.cpp and friends).
#pragma once

#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "uq/run/console.hpp"
#include "uq/run/transport.hpp"

namespace rftdem::app {

// Bad usage that CLI11 cannot see (an input file of the wrong kind, say): exit code 2.
class UsageError : public std::runtime_error {
  public:
    using std::runtime_error::runtime_error;
};

struct Options {
    std::string study_path;     // the positional file argument
    std::string output;         // -o, empty: the study's own
    std::int64_t threads = -1;  // -j, -1: the study's own
    std::string version;
    std::vector<std::string> overrides;  // --set section.key=value, applied to the study file
    std::string format = "text";         // report: text, json, csv
    std::string rows = "cells";          // report --format csv: cells, realizations or breaks
    bool cost = false;                   // report: the paired cost table
    int reference = 0;                   // report --cost: the reference sweep point
    std::string low_fidelity;            // report: a low-fidelity results file of the same fields
    int draws = 1;                       // field: realizations per grid point
    bool no_vtk = false;                 // field: skip the VTK files
    uq::Console::Level level = uq::Console::Level::normal;
    uq::Transport* transport = nullptr;  // run and calibrate: MPI under mpirun, else serial
};

int run_command(const Options&);
int calibrate_command(const Options&);
int field_command(const Options&);
int report_command(const Options&);
int check_command(const Options&);

}  // namespace rftdem::app
