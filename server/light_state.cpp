#include "server/light_state.h"

#include <algorithm>

#include "protocol/frame.h"

namespace lw {
namespace {

constexpr uint8_t kFieldBits[] = {protocol::FieldType, protocol::FieldPosition, protocol::FieldDirection,
                                  protocol::FieldIntensity, protocol::FieldRange, protocol::FieldCone};
constexpr int kPositionField = 1;
constexpr int kDirectionField = 2;
constexpr int kIntensityField = 3;
constexpr int kRangeField = 4;
constexpr int kAbsolutePositionBits = 48;
constexpr int kAbsoluteDirectionBits = 2 * protocol::kDirectionBitsPerAxis;
constexpr int kAbsoluteIntensityBits = 32;
constexpr int kAbsoluteRangeBits = 16;
// A handful of distinct (base version, encoding) pairs are live at once: clients that keep up sit
// one version behind; a few slow ones further. More than this and the oldest entry goes.
constexpr size_t kMaxCachedUpdates = 16;

}  // namespace

protocol::Bounds quantizationBoundsFor(const Scene& scene) {
    Bounds b = scene.bounds;
    for (const auto& l : scene.lights) {
        if (!l.light.isLocal()) continue;
        b.extend(l.light.position);
        if (l.animation.orbit) {
            b.extend(l.animation.orbitCenter - glm::vec3(l.animation.orbitRadius));
            b.extend(l.animation.orbitCenter + glm::vec3(l.animation.orbitRadius));
        }
    }
    const glm::vec3 margin = 0.01f * b.extent() + glm::vec3(1e-3f);
    return {b.min - margin, b.max + margin};
}

UpdateEncoding encodingFor(uint32_t capabilities) {
    return {(capabilities & protocol::kCapabilityPositionDelta) != 0, (capabilities & protocol::kCapabilityMultipart) != 0,
            (capabilities & protocol::kCapabilityZstd) != 0, (capabilities & protocol::kCapabilityFieldDeltas) != 0};
}

namespace {

bool sameInput(const Light& a, const Light& b) {
    return a.type == b.type && a.position == b.position && a.direction == b.direction && a.intensity == b.intensity &&
           a.rangeMeters == b.rangeMeters && a.cosInner == b.cosInner && a.cosOuter == b.cosOuter;
}

}  // namespace

size_t LightState::replace(const std::vector<Light>& lights) {
    // Called every server tick with the whole set (16k VPLs on atrium), of which one moving light's
    // few hundred change: the unchanged rest must cost a comparison, not a quantisation and a tree
    // search. The solver emits lights in id order, so the map is walked with a hint.
    const uint64_t next = version_ + 1;
    const uint64_t pass = ++replaceCount_;
    size_t changes = 0;
    const auto& bounds = quantization_.sceneBounds;
    auto hint = entries_.begin();
    for (const Light& incoming : lights) {
        auto it = hint;
        bool inserted = false;
        if (it == entries_.end() || it->first != incoming.id) {
            it = entries_.lower_bound(incoming.id);
            if (it == entries_.end() || it->first != incoming.id) {
                it = entries_.emplace_hint(it, incoming.id, Entry{});
                inserted = true;
            }
        }
        hint = std::next(it);
        Entry& e = it->second;
        e.seenInReplace = pass;
        if (!inserted && !e.removed && sameInput(e.input, incoming)) continue;
        e.input = incoming;
        const Light q = protocol::quantized(incoming, quantization_);
        if (inserted || e.removed) {
            e.light = q;
            e.fieldVersion.fill(next);
            e.createdVersion = e.changedVersion = next;
            e.positionCode = protocol::encodePosition(q.position, bounds);
            e.previousPositionVersion = e.previousDirectionVersion = e.previousIntensityVersion = e.previousRangeVersion = kNoVersion;
            e.removed = false;
            ++liveCount_;
            ++changes;
            continue;
        }
        const uint8_t mask = protocol::diffMask(e.light, q, quantization_);
        if (mask == 0) continue;
        if (mask & protocol::FieldPosition) {
            // Receivers recover the old code by re-encoding the position they decoded; offer the
            // delta only where that round trip is exact (always, unless bounds are absurdly offset).
            const bool exact = protocol::encodePosition(protocol::decodePosition(e.positionCode, bounds), bounds) == e.positionCode;
            e.previousPositionCode = e.positionCode;
            e.previousPositionVersion = exact ? e.fieldVersion[kPositionField] : kNoVersion;
            e.positionCode = protocol::encodePosition(q.position, bounds);
        }
        // e.light holds decoded values, so these are the codes the client re-derives from what it holds.
        if (mask & protocol::FieldDirection) {
            e.previousDirectionCode = protocol::encodeOctahedral(e.light.direction, protocol::kDirectionBitsPerAxis);
            e.previousDirectionVersion = e.fieldVersion[kDirectionField];
        }
        if (mask & protocol::FieldIntensity) {
            e.previousIntensityCode = protocol::encodeRgb9e5(e.light.intensity);
            e.previousIntensityVersion = e.fieldVersion[kIntensityField];
        }
        if (mask & protocol::FieldRange) {
            e.previousRangeCode = protocol::encodeRange(e.light.rangeMeters);
            // decodeRange goes through libm's exp: offer a code change only where the round trip is
            // exact here, so a receiver's one-ulp-different exp still lands on the same code.
            const bool exact = protocol::encodeRange(protocol::decodeRange(e.previousRangeCode)) == e.previousRangeCode;
            e.previousRangeVersion = exact ? e.fieldVersion[kRangeField] : kNoVersion;
        }
        for (int f = 0; f < kFieldCount; ++f)
            if (mask & kFieldBits[f]) e.fieldVersion[f] = next;
        e.light = q;
        e.changedVersion = next;
        ++changes;
    }
    for (auto& [id, e] : entries_) {
        if (!e.removed && e.seenInReplace != pass) {
            e.removed = true;
            e.changedVersion = next;
            --liveCount_;
            ++changes;
        }
    }
    if (changes) version_ = next;
    return changes;
}

protocol::LightDelta LightState::deltaFor(uint32_t id, const Entry& e, uint64_t baseVersion, bool positionDelta, bool fieldDeltas) const {
    protocol::LightDelta d;
    d.id = id;
    d.value = e.light;
    if (baseVersion == 0 || e.createdVersion > baseVersion) {
        d.mask = protocol::kAllFields;
        return d;
    }
    d.mask = 0;
    for (int f = 0; f < kFieldCount; ++f)
        if (e.fieldVersion[f] > baseVersion) d.mask |= kFieldBits[f];
    // The client holds the previous code when it acknowledged a version at or after the one that
    // set it (and before the move, which the mask already says).
    if (positionDelta && (d.mask & protocol::FieldPosition) && e.previousPositionVersion != kNoVersion &&
        baseVersion >= e.previousPositionVersion) {
        const auto delta = protocol::positionCodeDelta(e.previousPositionCode, e.positionCode);
        if (protocol::positionDeltaBits(delta) < kAbsolutePositionBits) {
            d.mask = static_cast<uint8_t>((d.mask & ~protocol::FieldPosition) | protocol::FieldPositionDelta);
            d.positionDelta = delta;
        }
    }
    if (!fieldDeltas) return d;
    // Code changes (compact layout) where the client holds the previous code and the change is shorter.
    if ((d.mask & protocol::FieldDirection) && e.previousDirectionVersion != kNoVersion && baseVersion >= e.previousDirectionVersion) {
        const protocol::OctCode to = protocol::encodeOctahedral(e.light.direction, protocol::kDirectionBitsPerAxis);
        const protocol::DirectionCodeDelta change{static_cast<int16_t>(static_cast<int32_t>(to.u) - static_cast<int32_t>(e.previousDirectionCode.u)),
                                                  static_cast<int16_t>(static_cast<int32_t>(to.v) - static_cast<int32_t>(e.previousDirectionCode.v))};
        // The receiver ends on decode(to): offer the change only where that is the value held here.
        const bool exact = protocol::decodeOctahedral(to, protocol::kDirectionBitsPerAxis) == e.light.direction;
        if (exact && protocol::codeDeltaBits(change[0]) + protocol::codeDeltaBits(change[1]) < kAbsoluteDirectionBits) {
            d.codeDeltas |= protocol::FieldDirection;
            d.directionDelta = change;
        }
    }
    if ((d.mask & protocol::FieldIntensity) && e.previousIntensityVersion != kNoVersion && baseVersion >= e.previousIntensityVersion) {
        const uint32_t to = protocol::encodeRgb9e5(e.light.intensity), from = e.previousIntensityCode;
        // Same shared exponent (only the mantissas moved), and decode(to) is the value held here.
        if ((to >> 27) == (from >> 27) && protocol::decodeRgb9e5(to) == e.light.intensity) {
            protocol::IntensityCodeDelta change{};
            int bits = 0;
            for (int c = 0; c < 3; ++c) {
                change[static_cast<size_t>(c)] =
                    static_cast<int16_t>(static_cast<int32_t>((to >> (9 * c)) & 0x1ffu) - static_cast<int32_t>((from >> (9 * c)) & 0x1ffu));
                bits += protocol::codeDeltaBits(change[static_cast<size_t>(c)]);
            }
            if (bits < kAbsoluteIntensityBits) {
                d.codeDeltas |= protocol::FieldIntensity;
                d.intensityDelta = change;
            }
        }
    }
    if ((d.mask & protocol::FieldRange) && e.previousRangeVersion != kNoVersion && baseVersion >= e.previousRangeVersion) {
        const uint16_t to = protocol::encodeRange(e.light.rangeMeters);
        const auto change = static_cast<int16_t>(static_cast<uint16_t>(to - e.previousRangeCode));
        if (protocol::decodeRange(to) == e.light.rangeMeters && protocol::codeDeltaBits(change) < kAbsoluteRangeBits) {
            d.codeDeltas |= protocol::FieldRange;
            d.rangeDelta = change;
        }
    }
    return d;
}

protocol::LightUpdate LightState::changesSince(uint64_t baseVersion, bool positionDelta, bool fieldDeltas) const {
    protocol::LightUpdate update;
    update.compact = fieldDeltas;
    update.baseVersion = baseVersion;
    update.version = version_;
    for (const auto& [id, e] : entries_) {
        if (e.changedVersion <= baseVersion) continue;
        if (e.removed) {
            if (e.createdVersion > baseVersion) continue;  // born and gone since the client looked
            protocol::LightDelta d;
            d.id = id;
            d.value = e.light;
            d.mask = protocol::FieldRemoved;
            update.deltas.push_back(d);
            continue;
        }
        update.deltas.push_back(deltaFor(id, e, baseVersion, positionDelta, fieldDeltas));
    }
    return update;
}

std::shared_ptr<const EncodedUpdate> LightState::encode(protocol::LightUpdate update, UpdateEncoding encoding) const {
    // The layout is the client's choice; code changes exist only in the compact one.
    update.compact = encoding.fieldDeltas;
    if (!update.compact) {
        for (const auto& d : update.deltas)
            if (d.codeDeltas) return nullptr;
    }
    auto out = std::make_shared<EncodedUpdate>();
    out->baseVersion = update.baseVersion;
    out->version = update.version;
    out->deltaCount = update.deltas.size();
    auto add = [&](std::vector<uint8_t> frame) {
        if (encoding.zstd) protocol::compressFrame(frame);
        out->bytes += frame.size();
        out->frames.push_back(std::make_shared<const std::vector<uint8_t>>(std::move(frame)));
    };
    std::vector<uint8_t> whole = protocol::encodeFrame(update, quantization_);
    if (!whole.empty()) {
        add(std::move(whole));
        return out;
    }
    // Over one frame (kMaxFrameBytes): parts, or nothing for a client that cannot take them.
    if (!encoding.multipart) return nullptr;
    for (const auto& part : protocol::splitUpdate(std::move(update), protocol::safeDeltasPerPart(encoding.fieldDeltas))) {
        std::vector<uint8_t> frame = protocol::encodeFrame(part, quantization_);
        if (frame.empty()) return nullptr;
        add(std::move(frame));
    }
    return out;
}

std::shared_ptr<const EncodedUpdate> LightState::encodedChangesSince(uint64_t baseVersion, UpdateEncoding encoding) const {
    if (cacheVersion_ != version_) {
        cache_.clear();
        cacheVersion_ = version_;
    }
    const CacheKey key{baseVersion, encoding};
    for (const auto& [k, v] : cache_)
        if (k == key) return v;
    auto encoded = encode(changesSince(baseVersion, encoding.positionDelta, encoding.fieldDeltas), encoding);
    if (cache_.size() >= kMaxCachedUpdates) cache_.erase(cache_.begin());
    cache_.emplace_back(key, encoded);
    return encoded;
}

std::vector<uint32_t> LightState::mostImportant(size_t budget) const {
    if (rankingVersion_ != version_) {
        std::vector<std::pair<float, uint32_t>> scored;
        scored.reserve(liveCount_);
        for (const auto& [id, e] : entries_) {
            if (e.removed) continue;
            const Light& l = e.light;
            const float luminance = 0.2126f * l.intensity.r + 0.7152f * l.intensity.g + 0.0722f * l.intensity.b;
            // Primary lights always come first: they carry the direct light, a VPL only a share of a bounce.
            const float score = l.type == LightType::Vpl ? luminance * l.rangeMeters * l.rangeMeters : INFINITY;
            scored.emplace_back(score, id);
        }
        std::sort(scored.begin(), scored.end(), [](const auto& a, const auto& b) { return a.first > b.first || (a.first == b.first && a.second < b.second); });
        ranking_.clear();
        for (const auto& [score, id] : scored) ranking_.push_back(id);
        rankingVersion_ = version_;
    }
    std::vector<uint32_t> ids(ranking_.begin(), ranking_.begin() + static_cast<std::ptrdiff_t>(std::min(budget, ranking_.size())));
    std::sort(ids.begin(), ids.end());
    return ids;
}

protocol::LightUpdate LightState::changesForSubset(uint64_t baseVersion, const std::vector<uint32_t>& held, const std::vector<uint32_t>& wanted,
                                                   bool positionDelta, bool fieldDeltas) const {
    protocol::LightUpdate update;
    update.compact = fieldDeltas;
    update.baseVersion = baseVersion;
    update.version = version_;
    // Both lists are sorted: one merge walk.
    size_t h = 0, w = 0;
    while (h < held.size() || w < wanted.size()) {
        const bool takeHeld = w == wanted.size() || (h < held.size() && held[h] < wanted[w]);
        const bool takeWanted = h == held.size() || (w < wanted.size() && wanted[w] < held[h]);
        if (takeHeld) {  // held, no longer wanted
            protocol::LightDelta d;
            d.id = held[h++];
            d.value.id = d.id;
            d.mask = protocol::FieldRemoved;
            update.deltas.push_back(d);
            continue;
        }
        const uint32_t id = wanted[w];
        const auto it = entries_.find(id);
        const bool have = !takeWanted;  // both lists hold it
        if (have) ++h;
        ++w;
        if (it == entries_.end() || it->second.removed) continue;  // mostImportant only returns live ids
        const Entry& e = it->second;
        if (!have) {
            protocol::LightDelta d = deltaFor(id, e, 0, false, false);
            update.deltas.push_back(d);
        } else if (e.changedVersion > baseVersion) {
            update.deltas.push_back(deltaFor(id, e, baseVersion, positionDelta, fieldDeltas));
        }
    }
    return update;
}

void LightState::pruneRemovedBefore(uint64_t oldestAckedVersion) {
    for (auto it = entries_.begin(); it != entries_.end();) {
        if (it->second.removed && it->second.changedVersion <= oldestAckedVersion) it = entries_.erase(it);
        else ++it;
    }
}

size_t LightState::memoryEstimateBytes() const {
    // A std::map node is the entry plus three pointers and a colour word.
    size_t bytes = entries_.size() * (sizeof(Entry) + sizeof(uint32_t) + 4 * sizeof(void*)) + ranking_.capacity() * sizeof(uint32_t);
    for (const auto& [key, update] : cache_)
        if (update) bytes += update->bytes + sizeof(EncodedUpdate);
    return bytes;
}

}  // namespace lw
