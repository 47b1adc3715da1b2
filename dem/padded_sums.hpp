#pragma once
// Sums of force and torque padded to four doubles a ball (x, y, z, then a lane that is added to
// but never used: it stays +0), on 64-byte boundaries: where the processor has AVX2 or AVX-512
// the bond kernel adds each bond's outputs into them as 256-bit records, two adds where the balls'
// xyz arrays take six. The scene keeps one such sum for all its laws, contacts and walls; the
// step's last loop takes it into the balls' arrays and restarts it for the next step
// (Scene::set_padded_sums).
#include <cstddef>
#include <cstdint>
#include <new>
#include <vector>

namespace rftdem::dem {

// Storage on cache-line boundaries: the bond batch's rows are whole cache lines long, so with
// the base aligned every row is, and the kernel's vector loads and stores never straddle two
// lines (malloc gives 16 bytes).
template <class T, std::size_t Alignment = 64>
struct CacheAligned {
    using value_type = T;
    CacheAligned() = default;
    template <class U>
    CacheAligned(const CacheAligned<U, Alignment>&) {}
    template <class U>
    struct rebind {
        using other = CacheAligned<U, Alignment>;
    };
    T* allocate(std::size_t n) {
        return static_cast<T*>(::operator new(n * sizeof(T), std::align_val_t(Alignment)));
    }
    void deallocate(T* p, std::size_t) { ::operator delete(p, std::align_val_t(Alignment)); }
    friend bool operator==(const CacheAligned&, const CacheAligned&) { return true; }
};

using PaddedSums = std::vector<double, CacheAligned<double>>;

// Whether this build has the padded scatter (AVX2, or AVX-512F and VL).
#if defined(__AVX2__)
inline constexpr bool kPaddedSums = true;
#else
inline constexpr bool kPaddedSums = false;
#endif

// balls x (x, y, z) at xyz into balls x (x, y, z, +0) at padded (64-byte aligned: the groups of
// eight balls are whole 512-bit loads and stores), and back (the fourth lane dropped). The same
// doubles, bit for bit.
void pad_xyz(const double* xyz, double* padded, std::int64_t balls);
void unpad_xyz(const double* padded, double* xyz, std::int64_t balls);
// unpad_xyz, and each ball's padded record then set to start the next sum: pad_xyz of
// `restart` (balls x (x, y, z)), or +0 where restart is null. One pass over the records while
// they are in cache, in place of a conversion now and a fill at the next step's start.
void unpad_xyz_restart(double* padded, double* xyz, const double* restart, std::int64_t balls);

}  // namespace rftdem::dem
