#pragma once
// The client's copy of the server's lights (thesis §4.2: "received updates are integrated into the
// client's light list"). The network thread applies updates; the renderer takes a copy at frame
// start, so a frame never sees half an update.
#include <cstdint>
#include <map>
#include <mutex>
#include <string>
#include <vector>

#include "protocol/messages.h"
#include "shared/light.h"

namespace lw {

class LightTable {
public:
    // Applies `update` on top of the current version. Returns false (changing nothing) when it does
    // not apply: a delta against a version this table does not hold, or a malformed delta.
    // `quantization` is the Welcome's: FieldPositionDelta moves a position code, which lives in its bounds.
    bool apply(const protocol::LightUpdate& update, std::string& error);
    bool apply(const protocol::LightUpdate& update, const protocol::QuantizationContext& quantization, std::string& error);
    // Every light, sorted by id (for tests and tools).
    std::vector<Light> lights() const;

    // Copies the lights into `out` when they changed since `seenGeneration`; returns whether it did.
    bool snapshotIfChanged(uint64_t& seenGeneration, std::vector<Light>& out) const;
    uint64_t version() const;
    size_t size() const;

private:
    mutable std::mutex mutex_;
    std::map<uint32_t, Light> lights_;
    uint64_t version_ = 0;
    uint64_t generation_ = 0;  // bumps on every applied update
};

}  // namespace lw
