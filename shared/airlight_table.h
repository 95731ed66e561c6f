#pragma once
// A precomputed table of the airlight's one transcendental (thesis §3.1; Sun et al. 2005 tabulate their
// F(u, v) the same way): airlightTail(T, a) of shared/medium.h, so that the light-volume pass reads a
// texture where the closed form sums a 20-term complex series or a 24-deep continued fraction per
// boundary fragment, twice. client/media/shaders/airlight.glsl (AIRLIGHT_TABLE) is the GPU twin of
// lookup(); tests/media/airlight_table_test.cpp measures both against the closed form.
//
// Coordinates: z = T (a - i), in polar form. The tail depends on T and a mostly through |z| (its
// series/asymptotic switch sits at |z| ~ 1 for every angle), so the table's axes are
//   x = phi / (pi/2),  phi = atan(1 / a) = -arg z   in [0, 1]   (a = 0 .. infinity)
//   y = c / (1 + c),   c = cbrt(|z|), |z| = T sqrt(1 + a^2)    in [0, 1]   (|z| = 0 .. infinity)
// and what it stores is the tail over its limits' shape
//   N(T, a) = phi / (1 + phi T (1 + a^2))
// (T -> 0: the angle phi; T -> infinity: 1 / (T (1 + a^2)), the integrand's first moment), a ratio
// between 0.80 and 1.07 everywhere that bilinear interpolation follows to 1.2e-5 of the tail at the
// default 128 x 512 (the cube root spreads |z| ~ 1, where the ratio bends most).
//
// Accuracy where it matters: the pass forms tail(a0) - exp(-T W) tail(a0 + W), so the table's error is
// relative to the airlight of the ray from the boundary on, unoccluded, not to the segment's own value;
// short segments, where that difference would cancel, take Gauss-Legendre and never read the table.
#include <vector>

namespace lw {

struct AirlightTable {
    int angles = 0;            // x samples (columns), phi = 0 first
    int radii = 0;             // y samples (rows), |z| = 0 first
    std::vector<float> ratio;  // tail / N, row-major: radii rows of `angles` floats

    // The table's tail(T, a), T >= 0, a >= 0, by bilinear interpolation between samples (texel centres
    // at the samples, as the GPU's linear filter reads an R32F texture of this size).
    float lookup(float T, float a) const;
};

// Samples airlightTail<double> on the grid above. angles, radii >= 2.
AirlightTable buildAirlightTable(int angles = 128, int radii = 512);

}  // namespace lw
