#include "shared/airlight_table.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "shared/medium.h"

namespace lw {
namespace {

constexpr double kHalfPi = std::numbers::pi / 2.0;

// The limits' shape N(T, a) with phi = atan(1 / a) (see the header).
template <class R>
R tailShape(R T, R a, R phi) {
    return phi / (R(1) + phi * T * (R(1) + a * a));
}

}  // namespace

AirlightTable buildAirlightTable(int angles, int radii) {
    AirlightTable table;
    table.angles = std::max(angles, 2);
    table.radii = std::max(radii, 2);
    table.ratio.resize(size_t(table.angles) * size_t(table.radii));
    for (int j = 0; j < table.radii; ++j) {
        const double y = double(j) / (table.radii - 1);
        for (int i = 0; i < table.angles; ++i) {
            // The end samples are limits: phi = 0 is a -> infinity and y = 1 is |z| -> infinity, taken
            // just inside (the ratio is flat to O(1e-7) there).
            const double x = std::min(double(i) / (table.angles - 1), 1.0 - 1e-7);
            const double phi = std::max(x * kHalfPi, 1e-7);
            const double c = j == table.radii - 1 ? 1e3 : y / (1.0 - y);
            const double r = c * c * c;
            const double a = 1.0 / std::tan(phi);
            const double T = r * std::sin(phi);  // |z| = T sqrt(1 + a^2) = T / sin(phi)
            const double tail = T > 0.0 ? airlightTail<double>(T, a) : phi;
            table.ratio[size_t(j) * table.angles + i] = float(tail / tailShape(T, a, phi));
        }
    }
    return table;
}

float AirlightTable::lookup(float T, float a) const {
    const float phi = std::atan2(1.0f, a);
    const float r = T * std::sqrt(1.0f + a * a);
    const float c = std::cbrt(r);
    const float x = std::clamp(phi / float(kHalfPi), 0.0f, 1.0f) * float(angles - 1);
    const float y = std::clamp(c / (1.0f + c), 0.0f, 1.0f) * float(radii - 1);
    const int i = std::min(int(x), angles - 2), j = std::min(int(y), radii - 2);
    const float fx = x - float(i), fy = y - float(j);
    const float* row0 = &ratio[size_t(j) * angles + i];
    const float* row1 = row0 + angles;
    const float v0 = row0[0] + fx * (row0[1] - row0[0]);
    const float v1 = row1[0] + fx * (row1[1] - row1[0]);
    return (v0 + fy * (v1 - v0)) * tailShape(T, a, phi);
}

}  // namespace lw
