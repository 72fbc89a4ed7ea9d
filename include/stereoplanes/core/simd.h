// SP_SIMD_CLONES: a function compiled twice, for AVX2 and for the baseline x86-64, the copy
// picked at load time by the CPU (GCC's target_clones). The two give the same results: AVX2 does
// not bring FMA, and the build contracts no floating-point expressions (ISO C++, -ffp-contract
// off), so a vectorised loop does the same operations, lane by lane. Empty elsewhere, and under
// AddressSanitizer (which does not support ifuncs).
#pragma once

#if defined(__GNUC__) && defined(__x86_64__) && !defined(__SANITIZE_ADDRESS__)
#define SP_SIMD_CLONES __attribute__((target_clones("avx2", "default")))
#else
#define SP_SIMD_CLONES
#endif
