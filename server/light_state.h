#pragma once
// The one lighting solution all clients share (thesis §4.2: "a single indirect illumination
// solution is valid for all clients"): id -> light, with the version at which each field last
// changed. A client is described by the version it acknowledged alone, so serving it needs no
// per-client copy of the lights: the deltas it lacks are the fields newer than its version.
#include <array>
#include <cstdint>
#include <map>
#include <vector>

#include "protocol/messages.h"
#include "shared/light.h"

namespace lw {

class LightState {
public:
    explicit LightState(protocol::QuantizationContext quantization) : quantization_(quantization) {}

    uint64_t version() const { return version_; }
    size_t size() const { return liveCount_; }

    // Makes `lights` the whole light set (ids need not be dense). Only differences that survive
    // quantisation count as changes, so sub-resolution wobble costs no bytes. Returns the number
    // of lights added, changed or removed; the version advances when that is non-zero.
    size_t replace(const std::vector<Light>& lights);

    // What brings a client that acknowledged `baseVersion` up to version(); 0 means it has nothing
    // and gets a snapshot. The update's version is version().
    protocol::LightUpdate changesSince(uint64_t baseVersion) const;

    // Forgets removed lights that every client has already been told about.
    void pruneRemovedBefore(uint64_t oldestAckedVersion);

    const protocol::QuantizationContext& quantization() const { return quantization_; }

private:
    static constexpr int kFieldCount = 6;  // type, position, direction, intensity, range, cone
    struct Entry {
        Light light;  // as the client will decode it (quantised)
        std::array<uint64_t, kFieldCount> fieldVersion{};
        uint64_t createdVersion = 0;
        uint64_t changedVersion = 0;
        bool removed = false;
    };

    protocol::QuantizationContext quantization_;
    std::map<uint32_t, Entry> entries_;
    uint64_t version_ = 0;
    size_t liveCount_ = 0;
};

}  // namespace lw
