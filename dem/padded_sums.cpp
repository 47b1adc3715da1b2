// Padded sums (padded_sums.hpp): eight balls at a time by two-source permutes where the
// processor has AVX-512, the rest one by one; a ball at a time by 256-bit loads and stores on
// AVX2.
#include "dem/padded_sums.hpp"

#include <algorithm>

#if defined(__AVX2__)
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

#elif defined(__AVX2__)
// A ball's record from its three doubles at in: the fourth lane set to +0. Every ball but the
// last is read by one 256-bit load (its fourth double is the next ball's x); the last ball's
// three are read one by one, nothing past them.
[[gnu::always_inline]] inline __m256d record(const double* in, bool last) {
    return last ? _mm256_setr_pd(in[0], in[1], in[2], 0.0)
                : _mm256_blend_pd(_mm256_loadu_pd(in), _mm256_setzero_pd(), 0x8);
}
// A record's three doubles to out: every ball but the last by one 256-bit store whose fourth
// lane lands on the next ball's x (written by that ball's store next), the last one by one.
[[gnu::always_inline]] inline void store_xyz(double* out, __m256d r, bool last) {
    if (!last) {
        _mm256_storeu_pd(out, r);
        return;
    }
    const __m128d xy = _mm256_castpd256_pd128(r);
    _mm_storeu_pd(out, xy);
    _mm_store_sd(out + 2, _mm256_extractf128_pd(r, 1));
}

// Four records at in into twelve doubles at out by permutes: three 256-bit stores.
[[gnu::always_inline]] inline void unpad4(const double* __restrict in, double* __restrict out) {
    const __m256d r0 = _mm256_load_pd(in), r1 = _mm256_load_pd(in + 4), r2 = _mm256_load_pd(in + 8),
                  r3 = _mm256_load_pd(in + 12);
    // x0 y0 z0 x1 | y1 z1 x2 y2 | z2 x3 y3 z3
    _mm256_storeu_pd(out, _mm256_blend_pd(r0, _mm256_permute4x64_pd(r1, 0x00), 0x8));
    _mm256_storeu_pd(out + 4, _mm256_blend_pd(_mm256_permute4x64_pd(r1, _MM_SHUFFLE(0, 0, 2, 1)),
                                              _mm256_permute2f128_pd(r2, r2, 0x00), 0xc));
    _mm256_storeu_pd(out + 8, _mm256_blend_pd(_mm256_permute4x64_pd(r3, _MM_SHUFFLE(2, 1, 0, 0)),
                                              _mm256_permute2f128_pd(r2, r2, 0x11), 0x1));
}

void pad_xyz(const double* __restrict xyz, double* __restrict padded, std::int64_t balls) {
    for (std::int64_t i = 0; i < balls; ++i)
        _mm256_store_pd(padded + 4 * i, record(xyz + 3 * i, i + 1 == balls));
}
void unpad_xyz(const double* __restrict padded, double* __restrict xyz, std::int64_t balls) {
    std::int64_t i = 0;
    for (; i + 4 <= balls; i += 4) unpad4(padded + 4 * i, xyz + 3 * i);
    for (; i < balls; ++i) store_xyz(xyz + 3 * i, _mm256_load_pd(padded + 4 * i), i + 1 == balls);
}
// The scene calls it on chunks of balls whose records stay in L1, so two passes cost about what
// one fused pass did (1.01 [1.00, 1.03] of its time over a 1.18 mm run, AVX2 build on a Zen 5).
void unpad_xyz_restart(double* __restrict padded, double* __restrict xyz,
                       const double* __restrict restart, std::int64_t balls) {
    unpad_xyz(padded, xyz, balls);
    if (restart)
        pad_xyz(restart, padded, balls);
    else
        std::fill(padded, padded + 4 * balls, 0.0);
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
