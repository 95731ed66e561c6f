#include "server/light_state.h"

#include <unordered_set>

namespace lw {
namespace {

constexpr uint8_t kFieldBits[] = {protocol::FieldType, protocol::FieldPosition, protocol::FieldDirection,
                                  protocol::FieldIntensity, protocol::FieldRange, protocol::FieldCone};
constexpr uint8_t kAllFields = protocol::FieldType | protocol::FieldPosition | protocol::FieldDirection |
                               protocol::FieldIntensity | protocol::FieldRange | protocol::FieldCone;

}  // namespace

size_t LightState::replace(const std::vector<Light>& lights) {
    const uint64_t next = version_ + 1;
    size_t changes = 0;
    std::unordered_set<uint32_t> present;
    present.reserve(lights.size());
    for (const Light& incoming : lights) {
        present.insert(incoming.id);
        const Light q = protocol::quantized(incoming, quantization_);
        auto [it, inserted] = entries_.try_emplace(incoming.id);
        Entry& e = it->second;
        if (inserted || e.removed) {
            e.light = q;
            e.fieldVersion.fill(next);
            e.createdVersion = e.changedVersion = next;
            e.removed = false;
            ++liveCount_;
            ++changes;
            continue;
        }
        const uint8_t mask = protocol::diffMask(e.light, q, quantization_);
        if (mask == 0) continue;
        for (int f = 0; f < kFieldCount; ++f)
            if (mask & kFieldBits[f]) e.fieldVersion[f] = next;
        e.light = q;
        e.changedVersion = next;
        ++changes;
    }
    for (auto& [id, e] : entries_) {
        if (!e.removed && !present.count(id)) {
            e.removed = true;
            e.changedVersion = next;
            --liveCount_;
            ++changes;
        }
    }
    if (changes) version_ = next;
    return changes;
}

protocol::LightUpdate LightState::changesSince(uint64_t baseVersion) const {
    protocol::LightUpdate update;
    update.baseVersion = baseVersion;
    update.version = version_;
    for (const auto& [id, e] : entries_) {
        if (e.changedVersion <= baseVersion) continue;
        protocol::LightDelta d;
        d.id = id;
        d.value = e.light;
        if (e.removed) {
            if (e.createdVersion > baseVersion) continue;  // born and gone since the client looked
            d.mask = protocol::FieldRemoved;
        } else if (baseVersion == 0 || e.createdVersion > baseVersion) {
            d.mask = kAllFields;
        } else {
            d.mask = 0;
            for (int f = 0; f < kFieldCount; ++f)
                if (e.fieldVersion[f] > baseVersion) d.mask |= kFieldBits[f];
        }
        update.deltas.push_back(d);
    }
    return update;
}

void LightState::pruneRemovedBefore(uint64_t oldestAckedVersion) {
    for (auto it = entries_.begin(); it != entries_.end();) {
        if (it->second.removed && it->second.changedVersion <= oldestAckedVersion) it = entries_.erase(it);
        else ++it;
    }
}

}  // namespace lw
