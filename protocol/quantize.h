#pragma once
// Quantisers for light records (DESIGN.md, "Protocol"): each maps a float field to a small integer
// code and back, and states the bound on |decoded - input| beside it as a function the tests check.
// Every encoder accepts any float (NaN, Inf, huge, tiny) and clamps to its domain; no decoder ever
// returns NaN or Inf. Arithmetic lives in quantize.cpp, built with -ffp-contract=off, so a given input
// gives the same code on every CPU.
#include <cstdint>

#include <glm/glm.hpp>

namespace lw::protocol {

// An axis-aligned box in world space [m]. Valid when every component is finite, min <= max per axis
// and the extent max - min is finite; min == max on an axis is valid (every position lands on min).
struct Bounds {
    glm::vec3 min{0.0f};
    glm::vec3 max{0.0f};
    bool operator==(const Bounds&) const = default;
};
bool isValid(const Bounds& bounds);

// What a message needs beyond its own bytes to be read or written: the scene bounds that position
// codes are relative to (sent once, in Welcome).
struct QuantizationContext {
    Bounds sceneBounds;
};

// --- Unit vectors: octahedral map, 2 x bitsPerAxis bits ---------------------------------------------
// The sphere is folded onto the octahedron |x|+|y|+|z| = 1 and unfolded onto the square [-1, 1]^2;
// each axis gets codes [0, 2^bits - 2] so that 0 and +-1 are exact: axis-aligned normals (walls and
// floors, the common VPL case) round-trip exactly.
// Bound: a code is within e = 1/(2^bits - 2) of the exact square point per axis; the unfold has 3D
// slope <= sqrt(6) e and the octahedron's points have |p| >= 1/sqrt(3), so the angle to the input is
// <= sqrt(18) e < 4.25 e (+1e-5 for float rounding). For 12 bits: 1.04e-3 rad = 0.060 degrees
// (the bound is nearly tight: the measured maximum over 200k random vectors is 1.02e-3 rad).
// encode(decode(code)) == code for every code a writer produces, so a receiver's decoded vector
// re-encodes to what it was sent.
// Zero-length or non-finite inputs encode as (0, 0, -1), lw::Light's default direction.
constexpr int kMinOctBits = 2;
constexpr int kMaxOctBits = 16;
struct OctCode {
    uint32_t u = 0;
    uint32_t v = 0;
    bool operator==(const OctCode&) const = default;
};
constexpr uint32_t octMaxCode(int bitsPerAxis) { return (1u << bitsPerAxis) - 2u; }
constexpr float octMaxAngularErrorRadians(int bitsPerAxis) {
    return 4.25f / static_cast<float>(octMaxCode(bitsPerAxis)) + 1e-5f;
}
OctCode encodeOctahedral(const glm::vec3& direction, int bitsPerAxis);
glm::vec3 decodeOctahedral(OctCode code, int bitsPerAxis);  // unit length; codes are clamped

// --- HDR colour: RGB9E5 shared exponent, 32 bits ------------------------------------------------------
// Layout (EXT_texture_shared_exponent): r | g << 9 | b << 18 | exponent << 27, value = m * 2^(e - 24).
// Domain: each channel is clamped to [0, kRgb9e5Max] (negative and NaN -> 0, +Inf -> max) before encoding.
// Bound: with c the clamped input and cmax its largest channel, every channel obeys
//   |decoded - c| <= cmax / 511 + 2^-25,
// i.e. relative error <= 1/511 (0.2 %) of the brightest channel for cmax >= 2^-15; below 2^-25 a
// channel may flush to 0. A VPL dimmer than 3e-8 W/sr is invisible at any display exposure we use.
constexpr float kRgb9e5Max = 65408.0f;  // 511 * 2^7
uint32_t encodeRgb9e5(const glm::vec3& rgb);
glm::vec3 decodeRgb9e5(uint32_t code);
glm::vec3 clampRgb9e5Input(const glm::vec3& rgb);  // what encodeRgb9e5 actually encodes
float rgb9e5MaxAbsError(const glm::vec3& clampedRgb);

// --- Position in scene bounds: 3 x 16 bits -------------------------------------------------------------
// code = round((p - min) / extent * 65535) per axis, clamped to the bounds (NaN -> min).
// Bound for p inside the bounds: |decoded - p| <= extent / 65535 / 2 + max(|min|, |max|) * 2^-23 per axis
// (the second term is the float rounding of the decoded coordinate). Positions outside the bounds are
// clamped, so the server must send bounds that hold every light.
struct PositionCode {
    uint16_t x = 0;
    uint16_t y = 0;
    uint16_t z = 0;
    bool operator==(const PositionCode&) const = default;
};
PositionCode encodePosition(const glm::vec3& position, const Bounds& bounds);
glm::vec3 decodePosition(PositionCode code, const Bounds& bounds);
glm::vec3 positionMaxError(const Bounds& bounds);

// --- Range: log-encoded, 16 bits in [1e-4, 1e6] m --------------------------------------------------
// code = round(ln(r / 1e-4) / ln(1e10) * 65535); one code step is a factor exp(ln(1e10)/65535) =
// 1 + 3.51e-4, so for r inside the domain |decoded - r| / r <= exp(step/2) - 1 = 1.757e-4 (+ float
// rounding: kRangeMaxRelativeError). Outside the domain r is clamped (NaN -> 1e-4: a light with no reach).
constexpr float kRangeMinMeters = 1e-4f;
constexpr float kRangeMaxMeters = 1e6f;
constexpr float kRangeMaxRelativeError = 1.758e-4f;
uint16_t encodeRange(float rangeMeters);
float decodeRange(uint16_t code);

// --- Spot cone cosines: [-1, 1] at resolution 1/4096 (8192 steps, 14 bits) ----------------------------
// Bound: |decoded - clamp(c, -1, 1)| <= 1/8192 (+ float rounding of the result); NaN -> -1.
constexpr float kConeMin = -1.0f;
constexpr float kConeMax = 1.0f;
constexpr float kConeResolution = 1.0f / 4096.0f;
constexpr uint32_t kConeSteps = 8192;
uint32_t encodeCone(float cosAngle);
float decodeCone(uint32_t code);

}  // namespace lw::protocol
