#include "protocol/bitstream.h"

#include <algorithm>
#include <cmath>

namespace lw::protocol {

// Arithmetic is done in double so the code for a float input is the exact rounding of the real
// quotient in every case that matters, and this file is built with -ffp-contract=off so no CPU fuses
// it into a different result (CONVENTIONS.md, mas-bandwidth/serialize).

QuantizedRange quantizedRange(float min, float max, float resolution) {
    QuantizedRange r;
    if (!std::isfinite(min) || !std::isfinite(max) || !std::isfinite(resolution)) return r;
    if (!(min <= max) || !(resolution > 0.0f)) return r;
    const double steps = std::ceil((double{max} - double{min}) / double{resolution});
    if (!(steps <= static_cast<double>(1u << 31))) return r;
    r.steps = static_cast<uint32_t>(steps);
    r.bits = bitsRequired(r.steps);
    r.valid = true;
    return r;
}

uint32_t quantizeToCode(float v, float min, float max, uint32_t steps) {
    if (steps == 0 || std::isnan(v)) return 0;  // NaN writes min: finite, and obviously wrong in a dump
    const double clamped = std::clamp(double{v}, double{min}, double{max});
    const double t = (clamped - double{min}) / (double{max} - double{min}) * static_cast<double>(steps);
    const double code = std::floor(t + 0.5);
    return static_cast<uint32_t>(std::clamp(code, 0.0, static_cast<double>(steps)));
}

float codeToQuantized(uint32_t code, float min, float max, uint32_t steps) {
    if (steps == 0) return min;
    const double v = double{min} + (double{max} - double{min}) * static_cast<double>(code) / static_cast<double>(steps);
    return std::clamp(static_cast<float>(v), min, max);
}

}  // namespace lw::protocol
