#pragma once
// Helpers shared by the protocol tests.
#include <cstdint>
#include <algorithm>
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "protocol/messages.h"
#include "shared/light.h"

namespace lw::protocol::test {

inline std::string toHex(const std::vector<uint8_t>& bytes) {
    static const char* digits = "0123456789abcdef";
    std::string s;
    for (uint8_t b : bytes) {
        s += digits[b >> 4];
        s += digits[b & 15];
    }
    return s;
}

inline std::vector<uint8_t> fromHex(const std::string& hex) {
    std::vector<uint8_t> bytes;
    auto nibble = [](char c) { return c <= '9' ? c - '0' : c - 'a' + 10; };
    for (size_t i = 0; i + 1 < hex.size(); i += 2) {
        bytes.push_back(static_cast<uint8_t>(nibble(hex[i]) << 4 | nibble(hex[i + 1])));
    }
    return bytes;
}

inline lw::Light randomLight(std::mt19937& rng, const Bounds& bounds, uint32_t id) {
    std::uniform_real_distribution<float> unit(0.0f, 1.0f);
    std::normal_distribution<float> normal(0.0f, 1.0f);
    lw::Light light;
    light.id = id;
    light.type = static_cast<LightType>(rng() % 4);
    for (int a = 0; a < 3; ++a) light.position[a] = glm::mix(bounds.min[a], bounds.max[a], unit(rng));
    glm::vec3 d(normal(rng), normal(rng), normal(rng));
    light.direction = glm::length(d) > 1e-3f ? glm::normalize(d) : glm::vec3(0, 0, -1);
    const float peak = std::exp2(-10.0f + 24.0f * unit(rng));
    light.intensity = glm::vec3(unit(rng), unit(rng), unit(rng)) * peak;
    light.rangeMeters = std::exp2(-10.0f + 30.0f * unit(rng));
    light.cosOuter = unit(rng) * 2.0f - 1.0f;
    light.cosInner = glm::mix(light.cosOuter, 1.0f, unit(rng));
    return light;
}

// A random update: sparse-or-dense ids, random masks (some removals), shuffled order.
inline LightUpdate randomUpdate(std::mt19937& rng, const Bounds& bounds, size_t count) {
    LightUpdate update;
    update.baseVersion = rng() % 3 == 0 ? 0 : rng() % 1000 + 1;
    update.version = update.baseVersion + 1 + rng() % 1000;
    uint32_t id = rng() % 4 == 0 ? static_cast<uint32_t>(rng()) % 1000000u : 0u;
    for (size_t i = 0; i < count; ++i) {
        LightDelta delta;
        delta.id = id;
        if (rng() % 10 == 0) {
            delta.mask = FieldRemoved;
            delta.value.id = id;
        } else {
            delta.mask = static_cast<uint8_t>(rng() % 64);
            delta.value = randomLight(rng, bounds, id);
        }
        update.deltas.push_back(delta);
        const uint32_t step = rng() % 3 == 0 ? 1u + static_cast<uint32_t>(rng() % 5000) : 1u;
        if (id > UINT32_MAX - step) break;
        id += step;
    }
    std::shuffle(update.deltas.begin(), update.deltas.end(), rng);
    return update;
}

}  // namespace lw::protocol::test
