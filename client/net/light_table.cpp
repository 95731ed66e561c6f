#include "client/net/light_table.h"

#include <fmt/format.h>

namespace lw {

bool LightTable::apply(const protocol::LightUpdate& update, std::string& error) { return apply(update, {}, error); }

std::vector<Light> LightTable::lights() const {
    std::lock_guard lock(mutex_);
    std::vector<Light> out;
    out.reserve(lights_.size());
    for (const auto& [id, light] : lights_) out.push_back(light);
    return out;
}

bool LightTable::apply(const protocol::LightUpdate& update, const protocol::QuantizationContext& quantization, std::string& error) {
    std::lock_guard lock(mutex_);
    if (update.baseVersion != 0 && update.baseVersion != version_) {
        error = fmt::format("update applies to version {}, but this client holds version {}", update.baseVersion, version_);
        return false;
    }
    // Validate first, then apply in place: an update either applies whole or not at all.
    for (const auto& d : update.deltas) {
        if ((d.mask & protocol::FieldRemoved) && (update.baseVersion == 0 || !lights_.count(d.id))) {
            error = fmt::format("update removes light {}, which this client does not have", d.id);
            return false;
        }
        if ((d.mask & protocol::FieldPositionDelta) && (update.baseVersion == 0 || !lights_.count(d.id))) {
            error = fmt::format("update moves light {} relative to a position this client does not have", d.id);
            return false;
        }
    }
    if (update.baseVersion == 0) lights_.clear();
    for (const auto& d : update.deltas) {
        if (d.mask & protocol::FieldRemoved) {
            lights_.erase(d.id);
            continue;
        }
        auto [it, inserted] = lights_.try_emplace(d.id);
        it->second = protocol::applyDelta(it->second, d, quantization);
    }
    version_ = update.version;
    ++generation_;
    return true;
}

bool LightTable::snapshotIfChanged(uint64_t& seenGeneration, std::vector<Light>& out) const {
    std::lock_guard lock(mutex_);
    if (seenGeneration == generation_) return false;
    out.clear();
    out.reserve(lights_.size());
    for (const auto& [id, light] : lights_) out.push_back(light);
    seenGeneration = generation_;
    return true;
}

uint64_t LightTable::version() const {
    std::lock_guard lock(mutex_);
    return version_;
}

size_t LightTable::size() const {
    std::lock_guard lock(mutex_);
    return lights_.size();
}

}  // namespace lw
