// Padded sums (padded_sums.hpp): eight balls at a time by two-source permutes where the
// processor has AVX-512, the rest one by one.
#include "dem/padded_sums.hpp"

#if defined(__AVX512F__) && defined(__AVX512VL__)
#include <immintrin.h>
#endif

namespace rftdem::dem {

#if defined(__AVX512F__) && defined(__AVX512VL__)
constexpr __mmask8 kXyz = 0x7;  // a ball's three doubles (masked loads and stores of the rest)

// Eight balls: 24 doubles (x, y, z) at in into 32 (x, y, z, +0) at out (64-byte aligned), by
// permutes, and back.
[[gnu::always_inline]] inline void pad8(const double* __restrict in, double* __restrict out) {
    const __m512i i0 = _mm512_setr_epi64(0, 1, 2, 0, 3, 4, 5, 0);
    const __m512i i1 = _mm512_setr_epi64(6, 7, 8, 0, 9, 10, 11, 0);
    const __m512i i2 = _mm512_setr_epi64(4, 5, 6, 0, 7, 8, 9, 0);
    const __m512i i3 = _mm512_setr_epi64(2, 3, 4, 0, 5, 6, 7, 0);
    constexpr __mmask8 kRecords = 0x77;
    const __m512d v0 = _mm512_loadu_pd(in), v1 = _mm512_loadu_pd(in + 8),
                  v2 = _mm512_loadu_pd(in + 16);
    _mm512_store_pd(out, _mm512_maskz_permutexvar_pd(kRecords, i0, v0));
    _mm512_store_pd(out + 8, _mm512_maskz_permutex2var_pd(kRecords, v0, i1, v1));
    _mm512_store_pd(out + 16, _mm512_maskz_permutex2var_pd(kRecords, v1, i2, v2));
    _mm512_store_pd(out + 24, _mm512_maskz_permutexvar_pd(kRecords, i3, v2));
}
[[gnu::always_inline]] inline void unpad8(const double* __restrict in, double* __restrict out) {
    const __m512i o0 = _mm512_setr_epi64(0, 1, 2, 4, 5, 6, 8, 9);
    const __m512i o1 = _mm512_setr_epi64(2, 4, 5, 6, 8, 9, 10, 12);
    const __m512i o2 = _mm512_setr_epi64(5, 6, 8, 9, 10, 12, 13, 14);
    const __m512d a = _mm512_load_pd(in), b = _mm512_load_pd(in + 8), c = _mm512_load_pd(in + 16),
                  d = _mm512_load_pd(in + 24);
    _mm512_storeu_pd(out, _mm512_permutex2var_pd(a, o0, b));
    _mm512_storeu_pd(out + 8, _mm512_permutex2var_pd(b, o1, c));
    _mm512_storeu_pd(out + 16, _mm512_permutex2var_pd(c, o2, d));
}

void pad_xyz(const double* __restrict xyz, double* __restrict padded, std::int64_t balls) {
    std::int64_t i = 0;
    for (; i + 8 <= balls; i += 8) pad8(xyz + 3 * i, padded + 4 * i);
    for (; i < balls; ++i)
        _mm256_store_pd(padded + 4 * i, _mm256_maskz_loadu_pd(kXyz, xyz + 3 * i));
}
void unpad_xyz(const double* __restrict padded, double* __restrict xyz, std::int64_t balls) {
    std::int64_t i = 0;
    for (; i + 8 <= balls; i += 8) unpad8(padded + 4 * i, xyz + 3 * i);
    for (; i < balls; ++i) _mm256_mask_storeu_pd(xyz + 3 * i, kXyz, _mm256_load_pd(padded + 4 * i));
}
void unpad_xyz_restart(double* __restrict padded, double* __restrict xyz,
                       const double* __restrict restart, std::int64_t balls) {
    const __m512d zero = _mm512_setzero_pd();
    std::int64_t i = 0;
    for (; i + 8 <= balls; i += 8) {
        double* const rec = padded + 4 * i;
        unpad8(rec, xyz + 3 * i);
        if (restart)
            pad8(restart + 3 * i, rec);
        else
            for (int k = 0; k < 32; k += 8) _mm512_store_pd(rec + k, zero);
    }
    for (; i < balls; ++i) {
        _mm256_mask_storeu_pd(xyz + 3 * i, kXyz, _mm256_load_pd(padded + 4 * i));
        _mm256_store_pd(padded + 4 * i, restart ? _mm256_maskz_loadu_pd(kXyz, restart + 3 * i)
                                                : _mm256_setzero_pd());
    }
}

#else
void pad_xyz(const double* xyz, double* padded, std::int64_t balls) {
    for (std::int64_t i = 0; i < balls; ++i) {
        for (int c = 0; c < 3; ++c) padded[4 * i + c] = xyz[3 * i + c];
        padded[4 * i + 3] = 0.0;
    }
}
void unpad_xyz(const double* padded, double* xyz, std::int64_t balls) {
    for (std::int64_t i = 0; i < balls; ++i)
        for (int c = 0; c < 3; ++c) xyz[3 * i + c] = padded[4 * i + c];
}
void unpad_xyz_restart(double* padded, double* xyz, const double* restart, std::int64_t balls) {
    for (std::int64_t i = 0; i < balls; ++i) {
        for (int c = 0; c < 3; ++c) {
            xyz[3 * i + c] = padded[4 * i + c];
            padded[4 * i + c] = restart ? restart[3 * i + c] : 0.0;
        }
        padded[4 * i + 3] = 0.0;
    }
}
#endif

}  // namespace rftdem::dem
