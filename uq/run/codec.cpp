// The MPI record codec (codec.hpp).
#include "uq/run/codec.hpp"

#include <fmt/format.h>

namespace rftdem::uq::run_detail {

void put_vector(std::vector<char>& out, const std::vector<double>& v) {
    put<std::uint64_t>(out, v.size());
    for (double x : v) put(out, x);
}
std::vector<double> take_vector(const std::vector<char>& in, std::size_t& pos) {
    auto n = take<std::uint64_t>(in, pos);
    std::vector<double> v(n);
    for (auto& x : v) x = take<double>(in, pos);
    return v;
}

// different sources refuse each other's messages instead of misreading them), -1 for an error.
// The fields are those of uq/store/record.hpp's lists, in their order.
constexpr int kCodecVersion = 2;

template <class Record>
void put_fields(std::vector<char>& out, const Record& r, const FieldColumns<Record>& columns) {
    columns.for_each([&](const auto& c) {
        using T = std::decay_t<decltype(c.get(r))>;
        if constexpr (std::is_same_v<T, bool>)
            put<std::uint8_t>(out, c.get(r) ? 1 : 0);
        else
            put<T>(out, c.get(r));
    });
}

template <class Record>
void take_fields(const std::vector<char>& in, std::size_t& pos, Record& r,
                 const FieldColumns<Record>& columns) {
    columns.for_each([&](const auto& c) {
        using T = std::decay_t<decltype(c.get(r))>;
        if constexpr (std::is_same_v<T, bool>)
            c.field(r) = take<std::uint8_t>(in, pos) != 0;
        else
            c.field(r) = take<T>(in, pos);
    });
}

std::vector<char> encode(const RealizationRecord& r) {
    std::vector<char> out;
    put<int>(out, kCodecVersion);
    put_fields(out, r, realization_columns());
    put_vector(out, r.curve_displacement_m);
    put_vector(out, r.curve_force_n);
    put<std::uint64_t>(out, r.breaks.size());
    for (const auto& b : r.breaks) put_fields(out, b, break_columns());
    return out;
}

RealizationRecord decode(const std::vector<char>& in) {
    RealizationRecord r;
    std::size_t pos = 0;
    const int version = take<int>(in, pos);
    if (version != kCodecVersion)
        throw std::runtime_error(
            fmt::format("a realization message of codec version {}, this rftdem speaks {}: "
                        "every MPI rank must run the same build",
                        version, kCodecVersion));
    take_fields(in, pos, r, realization_columns());
    r.curve_displacement_m = take_vector(in, pos);
    r.curve_force_n = take_vector(in, pos);
    r.breaks.resize(take<std::uint64_t>(in, pos));
    for (auto& b : r.breaks) take_fields(in, pos, b, break_columns());
    if (pos != in.size()) throw std::runtime_error("a realization message longer than its fields");
    return r;
}

// An error message travels as a record with sweep_point = -1 and the text in the curve.
std::vector<char> encode_error(const std::string& message) {
    const int tag = -1;
    std::vector<char> out(sizeof tag + message.size());
    std::memcpy(out.data(), &tag, sizeof tag);
    if (!message.empty()) std::memcpy(out.data() + sizeof tag, message.data(), message.size());
    return out;
}

}  // namespace rftdem::uq::run_detail
