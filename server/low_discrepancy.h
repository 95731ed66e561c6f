#pragma once
// Halton points with a fixed Cranley-Patterson rotation per light: every light keeps the same sample
// sequence from tick to tick, so a light that moves a little moves its VPLs a little (what makes
// delta streaming pay off, thesis §4.2).
#include <cstdint>

namespace lw {

// 24 dimensions: emission takes up to 5, each of up to 8 bounces 2 more (instant_radiosity.cpp), so
// no two dimensions of one path share a base.
inline constexpr uint32_t kHaltonPrimes[] = {2, 3, 5, 7, 11, 13, 17, 19, 23, 29, 31, 37, 41, 43, 47, 53, 59, 61, 67, 71, 73, 79, 83, 89};
inline constexpr int kHaltonDimensions = sizeof(kHaltonPrimes) / sizeof(kHaltonPrimes[0]);

// Radical inverse of `index` in base kHaltonPrimes[dimension], in [0, 1).
inline double radicalInverse(int dimension, uint64_t index) {
    const uint32_t base = kHaltonPrimes[dimension % kHaltonDimensions];
    const double invBase = 1.0 / base;
    double invBaseN = 1.0, result = 0.0;
    while (index > 0) {
        const uint64_t next = index / base;
        result += static_cast<double>(index - next * base) * (invBaseN *= invBase);
        index = next;
    }
    return result < 1.0 ? result : 0x1.fffffffffffffp-1;
}

// A well-mixed 64-bit hash (splitmix64's finaliser) for per-light rotations.
inline uint64_t mix64(uint64_t x) {
    x += 0x9E3779B97F4A7C15ull;
    x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
    x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
    return x ^ (x >> 31);
}

inline double rotatedHalton(int dimension, uint64_t index, uint64_t seed) {
    const double shift = static_cast<double>(mix64(seed * 131 + static_cast<uint64_t>(dimension)) >> 11) * 0x1.0p-53;
    const double v = radicalInverse(dimension, index) + shift;
    return v >= 1.0 ? v - 1.0 : v;
}

}  // namespace lw
