#pragma once
// Internal to uq/run/: the bytes a realization's record, an error, or a checkpoint decision
// travels in between MPI ranks (a fixed little-endian layout of the plain fields).
#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <string>
#include <vector>

#include "uq/store/record.hpp"

namespace rftdem::uq::run_detail {

// ---- record codec for MPI: fixed little-endian layout of the plain fields ----
template <class T>
void put(std::vector<char>& out, const T& v) {
    const std::size_t at = out.size();
    out.resize(at + sizeof(T));
    std::memcpy(out.data() + at, &v, sizeof(T));
}
template <class T>
T take(const std::vector<char>& in, std::size_t& pos) {
    if (pos + sizeof(T) > in.size()) throw std::runtime_error("truncated realization message");
    T v;
    std::memcpy(&v, in.data() + pos, sizeof(T));
    pos += sizeof(T);
    return v;
}
void put_vector(std::vector<char>& out, const std::vector<double>& v);
std::vector<double> take_vector(const std::vector<char>& in, std::size_t& pos);

// A record as its message; throws std::runtime_error for a message of another build's codec or
// of the wrong length.
std::vector<char> encode(const RealizationRecord& r);
RealizationRecord decode(const std::vector<char>& in);
// An error message travels as a record with sweep_point = -1 and the text in the curve.
std::vector<char> encode_error(const std::string& message);

}  // namespace rftdem::uq::run_detail
