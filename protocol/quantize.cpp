#include "protocol/quantize.h"

#include <algorithm>
#include <cmath>

#include "protocol/bitstream.h"

namespace lw::protocol {

// All arithmetic is in double and rounded once at the end; the file is built with -ffp-contract=off
// (see protocol/CMakeLists.txt) so no compiler fuses it differently on another CPU.

namespace {

// +-1 from the sign bit, so -0 counts as negative: on the square's outer edge (u or v = +-1) the fold
// makes (u, v) and (u, -v) the same direction with a signed zero coordinate, and keeping that zero's
// sign lets encode(decode(code)) return the same code, which diffMask relies on.
double signNotZero(double v) { return std::copysign(1.0, v); }

// Clamps to [0, max]; NaN -> 0.
double clampFinite(double v, double max) {
    if (!(v > 0.0)) return 0.0;
    return v < max ? v : max;
}

double roundHalfUp(double v) { return std::floor(v + 0.5); }

}  // namespace

bool isValid(const Bounds& b) {
    for (int axis = 0; axis < 3; ++axis) {
        if (!std::isfinite(b.min[axis]) || !std::isfinite(b.max[axis])) return false;
        if (!(b.min[axis] <= b.max[axis])) return false;
        if (!std::isfinite(b.max[axis] - b.min[axis])) return false;
    }
    return true;
}

// --- octahedral --------------------------------------------------------------------------------------

OctCode encodeOctahedral(const glm::vec3& direction, int bitsPerAxis) {
    bitsPerAxis = std::clamp(bitsPerAxis, kMinOctBits, kMaxOctBits);
    double x = direction.x, y = direction.y, z = direction.z;
    const double l1 = std::abs(x) + std::abs(y) + std::abs(z);
    if (!std::isfinite(l1) || !(l1 > 0.0)) {
        x = 0.0, y = 0.0, z = -1.0;
    } else {
        x /= l1, y /= l1, z /= l1;
    }
    double u = x, v = y;
    if (z < 0.0) {
        u = (1.0 - std::abs(y)) * signNotZero(x);
        v = (1.0 - std::abs(x)) * signNotZero(y);
    }
    const double maxCode = octMaxCode(bitsPerAxis);
    auto toCode = [maxCode](double t) {
        const double c = roundHalfUp((std::clamp(t, -1.0, 1.0) + 1.0) * 0.5 * maxCode);
        return static_cast<uint32_t>(std::clamp(c, 0.0, maxCode));
    };
    return OctCode{toCode(u), toCode(v)};
}

glm::vec3 decodeOctahedral(OctCode code, int bitsPerAxis) {
    bitsPerAxis = std::clamp(bitsPerAxis, kMinOctBits, kMaxOctBits);
    const uint32_t maxCode = octMaxCode(bitsPerAxis);
    const double u = static_cast<double>(std::min(code.u, maxCode)) * 2.0 / maxCode - 1.0;
    const double v = static_cast<double>(std::min(code.v, maxCode)) * 2.0 / maxCode - 1.0;
    double x = u, y = v;
    const double z = 1.0 - std::abs(u) - std::abs(v);
    if (z < 0.0) {
        x = (1.0 - std::abs(v)) * signNotZero(u);
        y = (1.0 - std::abs(u)) * signNotZero(v);
    }
    // |(x, y, z)| >= 1/sqrt(3) on the octahedron, so this never divides by ~0.
    const double length = std::sqrt(x * x + y * y + z * z);
    return glm::vec3(static_cast<float>(x / length), static_cast<float>(y / length),
                     static_cast<float>(z / length));
}

// --- RGB9E5 ---------------------------------------------------------------------------------------------

namespace {
constexpr int kRgb9e5MantissaBits = 9;
constexpr int kRgb9e5ExponentBias = 15;
constexpr int kRgb9e5MaxExponent = 31;
constexpr int kRgb9e5ScaleOffset = kRgb9e5ExponentBias + kRgb9e5MantissaBits;  // value = m * 2^(e - 24)
}  // namespace

glm::vec3 clampRgb9e5Input(const glm::vec3& rgb) {
    return glm::vec3(static_cast<float>(clampFinite(rgb.r, kRgb9e5Max)),
                     static_cast<float>(clampFinite(rgb.g, kRgb9e5Max)),
                     static_cast<float>(clampFinite(rgb.b, kRgb9e5Max)));
}

uint32_t encodeRgb9e5(const glm::vec3& rgb) {
    const glm::vec3 c = clampRgb9e5Input(rgb);
    const double maxChannel = std::max({double{c.r}, double{c.g}, double{c.b}});
    if (!(maxChannel > 0.0)) return 0;
    int k = 0;
    std::frexp(maxChannel, &k);  // maxChannel = f * 2^k, f in [0.5, 1): floor(log2) = k - 1, exactly
    int exponent = std::max(0, k - 1 + 1 + kRgb9e5ExponentBias);
    // Rounding the largest mantissa up to 512 needs the next exponent. maxChannel <= 511 * 2^7 keeps
    // the exponent <= 31.
    if (roundHalfUp(std::ldexp(maxChannel, kRgb9e5ScaleOffset - exponent)) >= 512.0) ++exponent;
    exponent = std::min(exponent, kRgb9e5MaxExponent);
    auto mantissa = [exponent](double channel) {
        const double m = roundHalfUp(std::ldexp(channel, kRgb9e5ScaleOffset - exponent));
        return static_cast<uint32_t>(std::clamp(m, 0.0, 511.0));
    };
    return mantissa(c.r) | (mantissa(c.g) << 9) | (mantissa(c.b) << 18) |
           (static_cast<uint32_t>(exponent) << 27);
}

glm::vec3 decodeRgb9e5(uint32_t code) {
    const int exponent = static_cast<int>(code >> 27);
    auto channel = [exponent](uint32_t m) {
        return std::ldexp(static_cast<float>(m & 0x1ff), exponent - kRgb9e5ScaleOffset);  // exact
    };
    return glm::vec3(channel(code), channel(code >> 9), channel(code >> 18));
}

float rgb9e5MaxAbsError(const glm::vec3& clampedRgb) {
    const float maxChannel = std::max({clampedRgb.r, clampedRgb.g, clampedRgb.b, 0.0f});
    return maxChannel / 511.0f + std::ldexp(1.0f, -25);
}

// --- position --------------------------------------------------------------------------------------------

PositionCode encodePosition(const glm::vec3& position, const Bounds& bounds) {
    uint16_t code[3] = {0, 0, 0};
    for (int axis = 0; axis < 3; ++axis) {
        const double lo = bounds.min[axis];
        const double extent = double{bounds.max[axis]} - lo;
        if (!(extent > 0.0) || !std::isfinite(extent)) continue;  // degenerate axis: everything is min
        const double t = (double{position[axis]} - lo) / extent * 65535.0;
        const double c = std::isnan(t) ? 0.0 : roundHalfUp(std::clamp(t, 0.0, 65535.0));
        code[axis] = static_cast<uint16_t>(c);
    }
    return PositionCode{code[0], code[1], code[2]};
}

glm::vec3 decodePosition(PositionCode code, const Bounds& bounds) {
    const uint16_t codes[3] = {code.x, code.y, code.z};
    glm::vec3 p;
    for (int axis = 0; axis < 3; ++axis) {
        const double lo = bounds.min[axis];
        const double extent = double{bounds.max[axis]} - lo;
        if (!(extent > 0.0) || !std::isfinite(extent) || !std::isfinite(lo)) {
            p[axis] = std::isfinite(bounds.min[axis]) ? bounds.min[axis] : 0.0f;
            continue;
        }
        p[axis] = static_cast<float>(lo + extent * static_cast<double>(codes[axis]) / 65535.0);
    }
    return p;
}

glm::vec3 positionMaxError(const Bounds& bounds) {
    glm::vec3 e;
    for (int axis = 0; axis < 3; ++axis) {
        const double extent = double{bounds.max[axis]} - double{bounds.min[axis]};
        const double magnitude = std::max(std::abs(double{bounds.min[axis]}), std::abs(double{bounds.max[axis]}));
        e[axis] = static_cast<float>(extent / 65535.0 / 2.0 + magnitude * std::ldexp(1.0, -23));
    }
    return e;
}

// --- range -------------------------------------------------------------------------------------------------

namespace {
const double kLogRangeMin = std::log(double{kRangeMinMeters});
const double kLogRangeSpan = std::log(double{kRangeMaxMeters}) - kLogRangeMin;
}  // namespace

uint16_t encodeRange(float rangeMeters) {
    const double r = std::clamp(std::isnan(rangeMeters) ? double{kRangeMinMeters} : double{rangeMeters},
                                double{kRangeMinMeters}, double{kRangeMaxMeters});
    const double c = roundHalfUp((std::log(r) - kLogRangeMin) / kLogRangeSpan * 65535.0);
    return static_cast<uint16_t>(std::clamp(c, 0.0, 65535.0));
}

float decodeRange(uint16_t code) {
    const double r = std::exp(kLogRangeMin + kLogRangeSpan * static_cast<double>(code) / 65535.0);
    return std::clamp(static_cast<float>(r), kRangeMinMeters, kRangeMaxMeters);
}

// --- cone ----------------------------------------------------------------------------------------------------

uint32_t encodeCone(float cosAngle) { return quantizeToCode(cosAngle, kConeMin, kConeMax, kConeSteps); }
float decodeCone(uint32_t code) { return codeToQuantized(std::min(code, kConeSteps), kConeMin, kConeMax, kConeSteps); }

}  // namespace lw::protocol
