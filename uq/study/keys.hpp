#pragma once
// The schema's keys as the parser (study.cpp), the checks between keys (checks.cpp) and the
// parts that declare a section of their own (calibration/section.cpp) use them. Messages name
// the file (`where`), the key and the value.
#include "uq/study/schema.hpp"

#include <functional>
#include <string>
#include <vector>

namespace rftdem::uq::schema_detail {

// The schema's entry of `key`, or nullptr.
const Entry* find_entry(const std::string& key);
// " (did you mean 'x'?)" for the nearest candidate within a small edit distance, else "".
std::string did_you_mean(const std::string& wrong, const std::vector<std::string>& candidates);
// The section names the schema has ("study", "specimen", ...).
std::vector<std::string> section_names();
// Values as a study file writes them (shortest round-trip reals, quoted strings).
std::string format_real(double v);
std::string quote(const std::string& s);
std::string format_value(const Value& v);
// A key cut for a message, as values are.
std::string shown_key(const std::string& key);
// Throws StudyError "<where>: key '<key>' = <value>: <why>" (no value: without " = ").
[[noreturn]] void fail(const std::string& where, const std::string& key, const std::string& value,
                       const std::string& why);
// "a number", "a list of strings", ...: what a key of this kind expects.
const char* kind_name(Kind k);
void check_range(const Entry& e, double v, const std::string& where, const std::string& shown);
void check_choice(const Entry& e, const std::string& s, const std::string& where);
bool is_numeric_scalar(const Entry& e);
std::vector<std::string> numeric_keys();
// Applies one numeric value to a key with the schema's checks; `where` locates errors.
void set_numeric_at(Study& study, const std::string& key, double value, const std::string& where);
// The checks between keys (checks.cpp); `where` gives a key's place in the file.
void validate_cross(const Study& s, const std::function<std::string(const std::string&)>& where);

}  // namespace rftdem::uq::schema_detail
