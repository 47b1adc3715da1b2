// Machine-readable reports of a results file (`rftdem report --format json|csv`): what other
// tools (pandas, Dakota, OpenTURNS, a spreadsheet) read without scraping the text tables.
//
// JSON: one object,
//   {"file", "study", "rftdem_version",
//    "cells": [{sweep_point, label, diameter_m, records, failures, mean_strength_mpa,
//               sd_strength_mpa, confidence,
//               lsq: {m, m_lower, m_upper, sigma_c_mpa, sigma_c_lower_mpa, sigma_c_upper_mpa,
//               r_squared}, mle: {m, m_lower, m_upper, sigma_c_mpa, sigma_c_lower_mpa,
//               sigma_c_upper_mpa}, size_effect: {sizes, slope, slope_lower, slope_upper,
//               intercept, r_squared}, coordinates: {key: value}, metrics: {name: value}}],
//    "realizations": [{every column of /realizations in the results file, under the same
//               names (uq/store/record.hpp: sweep_point, realization, seed, diameter_m,
//               crushing_strength_mpa, failed_by_drop, ...), and breaks (their number)}],
//    "study_metrics": {name: value}}
// Units are in the names (_mpa, _n, _mm, _m, _s; the rest dimensionless). A number that is
// not finite (an interval of too few failures, a size effect of one size) is null; seeds
// (64-bit) are strings. "failed_by_drop" is true for a real failure (docs/model.md 5); only
// those enter the statistics.
// CSV: one header line, then one row per cell or per realization, with the same names
// (nested ones joined by '_', e.g. lsq_m_lower, coordinates_field.cov), empty where a value is
// missing.
#pragma once

#include <string>
#include <vector>

#include "uq/store/record.hpp"

namespace rftdem::uq {

struct ReportInput {
    std::string file;   // the results file, as named on the command line
    std::string study;  // the study's name
    std::string rftdem_version;
    const std::vector<SweepPointSummary>* cells = nullptr;
    const std::vector<RealizationRecord>* realizations = nullptr;
    const std::vector<NamedValue>* study_metrics = nullptr;
};

std::string report_json(const ReportInput& in);
std::string report_csv_cells(const ReportInput& in);
std::string report_csv_realizations(const ReportInput& in);
// Every bond break: sweep_point, realization, then the break_ columns of the results file.
std::string report_csv_breaks(const ReportInput& in);

// The crack records summarised per cell, as a text table: breaks per realization, the share
// in tension, the mean field coefficient of the broken bonds against that of the first tenth
// to break, where the first break came (plate travel over d, against the peak's), and how far
// from the centre the breaks lie (radius over d/2). Empty if no record holds breaks.
std::string crack_table(const std::vector<RealizationRecord>& records,
                        const std::vector<SweepPointSummary>& cells);

// A JSON string literal (quotes, backslashes and control characters escaped).
std::string json_string(const std::string& s);

}  // namespace rftdem::uq
