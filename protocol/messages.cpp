#include "protocol/messages.h"

#include <algorithm>
#include <numeric>

namespace lw::protocol {

// On the writing and measuring paths no serialize function below modifies its message (frame.h and
// measureBits rely on this to serialize const messages); values are copied into locals first.

const char* toString(MessageType type) {
    switch (type) {
        case MessageType::Hello: return "Hello";
        case MessageType::Welcome: return "Welcome";
        case MessageType::LightUpdate: return "LightUpdate";
        case MessageType::Ack: return "Ack";
        case MessageType::KeepAlive: return "KeepAlive";
        case MessageType::Error: return "Error";
        case MessageType::LightUpdatePart: return "LightUpdatePart";
        case MessageType::LightUpdateCompact: return "LightUpdateCompact";
        case MessageType::LightUpdatePartCompact: return "LightUpdatePartCompact";
    }
    return "unknown";
}

bool isKnownMessageType(uint8_t type) {
    return type >= static_cast<uint8_t>(MessageType::Hello) && type <= static_cast<uint8_t>(MessageType::LightUpdatePartCompact);
}

const char* toString(ErrorCode code) {
    switch (code) {
        case ErrorCode::None: return "none";
        case ErrorCode::BadMagic: return "bad magic (not a lightwire peer)";
        case ErrorCode::VersionMismatch: return "protocol version mismatch";
        case ErrorCode::Unauthorized: return "unauthorized";
        case ErrorCode::MalformedFrame: return "malformed frame";
        case ErrorCode::FrameTooLarge: return "frame too large";
        case ErrorCode::TooManyClients: return "too many clients";
        case ErrorCode::RateLimited: return "rate limited";
        case ErrorCode::SlowClient: return "client too slow";
        case ErrorCode::ServerShutdown: return "server shutting down";
        case ErrorCode::Internal: return "internal error";
        case ErrorCode::Timeout: return "timed out";
    }
    return "unknown";
}

// --- small fixed messages --------------------------------------------------------------------------------

namespace {

template <class Stream>
bool serializeUint16(Stream& stream, uint16_t& value) {
    uint32_t v = value;
    LW_SERIALIZE_CHECK(stream.serializeBits(v, 16));
    if constexpr (Stream::isReading) value = static_cast<uint16_t>(v);
    return true;
}

// A varint that must fit 32 bits: cheap for the small budgets clients usually send.
template <class Stream>
bool serializeVarint32(Stream& stream, uint32_t& value) {
    uint64_t v = value;
    LW_SERIALIZE_CHECK(stream.serializeVarint(v));
    if (v > UINT32_MAX) return false;
    if constexpr (Stream::isReading) value = static_cast<uint32_t>(v);
    return true;
}

}  // namespace

template <class Stream>
bool Hello::serialize(Stream& stream, const QuantizationContext&) {
    // Fixed preamble: never changes (checkHelloPreamble reads it without the rest).
    LW_SERIALIZE_CHECK(stream.serializeBits(magic, 32));
    LW_SERIALIZE_CHECK(serializeUint16(stream, version));
    LW_SERIALIZE_CHECK(serializeVarint32(stream, lightBudget));
    LW_SERIALIZE_CHECK(serializeVarint32(stream, bandwidthBytesPerSecond));
    LW_SERIALIZE_CHECK(stream.serializeBits(capabilities, 32));
    LW_SERIALIZE_CHECK(stream.serializeString(authToken, kMaxAuthTokenLength));
    LW_SERIALIZE_CHECK(stream.serializeString(clientName, kMaxClientNameLength));
    return true;
}

ErrorCode checkHelloPreamble(std::span<const uint8_t> helloPayload) {
    ReadStream stream(helloPayload);
    uint32_t magic = 0, version = 0;
    if (!stream.serializeBits(magic, 32) || !stream.serializeBits(version, 16)) return ErrorCode::MalformedFrame;
    if (magic != kMagic) return ErrorCode::BadMagic;
    if (version != kProtocolVersion) return ErrorCode::VersionMismatch;
    return ErrorCode::None;
}

template <class Stream>
bool Welcome::serialize(Stream& stream, const QuantizationContext&) {
    LW_SERIALIZE_CHECK(serializeUint16(stream, version));
    // Raw floats: the bounds define every position code after this, so they are sent exactly.
    for (int axis = 0; axis < 3; ++axis) LW_SERIALIZE_CHECK(stream.serializeFloat(sceneBounds.min[axis]));
    for (int axis = 0; axis < 3; ++axis) LW_SERIALIZE_CHECK(stream.serializeFloat(sceneBounds.max[axis]));
    if (!isValid(sceneBounds)) return false;
    LW_SERIALIZE_CHECK(stream.serializeUint64(sceneHash));
    LW_SERIALIZE_CHECK(stream.serializeBits(tickHz, 32));
    LW_SERIALIZE_CHECK(stream.serializeString(serverName, kMaxServerNameLength));
    return true;
}

template <class Stream>
bool ErrorMessage::serialize(Stream& stream, const QuantizationContext&) {
    uint16_t raw = static_cast<uint16_t>(code);
    LW_SERIALIZE_CHECK(serializeUint16(stream, raw));
    if constexpr (Stream::isReading) code = static_cast<ErrorCode>(raw);
    LW_SERIALIZE_CHECK(stream.serializeString(text, kMaxErrorTextLength));
    return true;
}

template <class Stream>
bool Ack::serialize(Stream& stream, const QuantizationContext&) {
    return stream.serializeVarint(version);
}

template <class Stream>
bool KeepAlive::serialize(Stream& stream, const QuantizationContext&) {
    return stream.serializeUint64(serverTimeMicros);
}

// --- light deltas -------------------------------------------------------------------------------------------

uint8_t fieldsUsedBy(LightType type) {
    switch (type) {
        case LightType::Point: return FieldType | FieldPosition | FieldIntensity | FieldRange;
        case LightType::Spot: return kAllFields;
        case LightType::Directional: return FieldType | FieldDirection | FieldIntensity;
        case LightType::Vpl: return FieldType | FieldPosition | FieldDirection | FieldIntensity | FieldRange;
    }
    return kAllFields;
}

namespace {

constexpr uint8_t kKnownMaskBits = kAllFields | FieldPositionDelta | FieldRemoved;
// Smallest delta a reader can meet: 1 id bit (dense) + 8 mask bits. Bounds the count before allocating.
constexpr size_t kMinLightDeltaBits = 9;
constexpr size_t kMinCompactLightDeltaBits = 2;  // dense id bit + "same shape" bit

bool isValidMask(uint32_t mask) {
    if ((mask & ~uint32_t{kKnownMaskBits}) != 0) return false;
    if ((mask & FieldRemoved) != 0 && mask != FieldRemoved) return false;
    if ((mask & FieldPosition) && (mask & FieldPositionDelta)) return false;
    return true;
}

uint32_t zigzag16(int16_t v) { return (static_cast<uint32_t>(static_cast<uint16_t>(v)) << 1 & 0xffffu) ^ (v < 0 ? 0xffffu : 0u); }
int16_t unzigzag16(uint32_t z) { return static_cast<int16_t>(static_cast<uint16_t>((z >> 1) ^ (0u - (z & 1u)))); }
// Smallest class c in [0, 3] whose 4 (c + 1) bits hold z.
uint32_t deltaClass(uint32_t z) { return z < 16u ? 0u : z < 256u ? 1u : z < 4096u ? 2u : 3u; }

// One int16 code change: a 2-bit class c, then zigzag(d) in 4 (c + 1) bits.
template <class Stream>
bool serializeCodeDelta(Stream& stream, int16_t& delta) {
    uint32_t z = zigzag16(delta);
    uint32_t cls = deltaClass(z);
    LW_SERIALIZE_CHECK(stream.serializeBits(cls, 2));
    LW_SERIALIZE_CHECK(stream.serializeBits(z, 4 * static_cast<int>(cls + 1)));
    if constexpr (Stream::isReading) {
        if (deltaClass(z) != cls) return false;  // not the shortest class: one encoding per value
        delta = unzigzag16(z);
    }
    return true;
}

// Reads into `values`; writes and measures from a copy, so the message is never modified.
template <class Stream, size_t N>
bool serializeCodeDeltas(Stream& stream, std::array<int16_t, N>& values) {
    std::array<int16_t, N> copy = values;
    for (size_t i = 0; i < N; ++i) LW_SERIALIZE_CHECK(serializeCodeDelta(stream, copy[i]));
    if constexpr (Stream::isReading) values = copy;
    return true;
}

template <class Stream>
bool serializePositionDelta(Stream& stream, PositionCodeDelta& delta) {
    return serializeCodeDeltas(stream, delta);
}

// `codeDeltas` (compact layout only): fields among kCodeDeltaFields sent as code changes instead.
template <class Stream>
bool serializeLightFields(Stream& stream, uint32_t mask, uint32_t codeDeltas, LightDelta& delta, const QuantizationContext& ctx) {
    lw::Light& light = delta.value;
    if (mask & FieldType) {
        uint32_t type = static_cast<uint32_t>(light.type);  // a writer's invalid enum fails the 2-bit check
        LW_SERIALIZE_CHECK(stream.serializeBits(type, 2));
        if constexpr (Stream::isReading) light.type = static_cast<LightType>(type);
    }
    if (mask & FieldPosition) {
        PositionCode code;
        if constexpr (Stream::isWriting) code = encodePosition(light.position, ctx.sceneBounds);
        uint32_t x = code.x, y = code.y, z = code.z;
        LW_SERIALIZE_CHECK(stream.serializeBits(x, 16));
        LW_SERIALIZE_CHECK(stream.serializeBits(y, 16));
        LW_SERIALIZE_CHECK(stream.serializeBits(z, 16));
        if constexpr (Stream::isReading) {
            light.position = decodePosition(
                PositionCode{static_cast<uint16_t>(x), static_cast<uint16_t>(y), static_cast<uint16_t>(z)},
                ctx.sceneBounds);
        }
    }
    if ((mask & FieldDirection) && (codeDeltas & FieldDirection)) {
        LW_SERIALIZE_CHECK(serializeCodeDeltas(stream, delta.directionDelta));
    } else if (mask & FieldDirection) {
        OctCode code;
        if constexpr (Stream::isWriting) code = encodeOctahedral(light.direction, kDirectionBitsPerAxis);
        constexpr uint32_t maxCode = octMaxCode(kDirectionBitsPerAxis);
        LW_SERIALIZE_CHECK(stream.serializeInt(code.u, 0u, maxCode));
        LW_SERIALIZE_CHECK(stream.serializeInt(code.v, 0u, maxCode));
        if constexpr (Stream::isReading) light.direction = decodeOctahedral(code, kDirectionBitsPerAxis);
    }
    if ((mask & FieldIntensity) && (codeDeltas & FieldIntensity)) {
        LW_SERIALIZE_CHECK(serializeCodeDeltas(stream, delta.intensityDelta));
    } else if (mask & FieldIntensity) {
        uint32_t code = 0;
        if constexpr (Stream::isWriting) code = encodeRgb9e5(light.intensity);
        LW_SERIALIZE_CHECK(stream.serializeBits(code, 32));
        if constexpr (Stream::isReading) light.intensity = decodeRgb9e5(code);
    }
    if ((mask & FieldRange) && (codeDeltas & FieldRange)) {
        int16_t change = delta.rangeDelta;
        LW_SERIALIZE_CHECK(serializeCodeDelta(stream, change));
        if constexpr (Stream::isReading) delta.rangeDelta = change;
    } else if (mask & FieldRange) {
        uint32_t code = 0;
        if constexpr (Stream::isWriting) code = encodeRange(light.rangeMeters);
        LW_SERIALIZE_CHECK(stream.serializeBits(code, 16));
        if constexpr (Stream::isReading) light.rangeMeters = decodeRange(static_cast<uint16_t>(code));
    }
    if (mask & FieldCone) {
        // [-1, 1] at 1/4096 each (kConeMin, kConeMax, kConeResolution): 14 bits.
        float cosInner = light.cosInner, cosOuter = light.cosOuter;
        LW_SERIALIZE_CHECK(stream.serializeQuantized(cosInner, kConeMin, kConeMax, kConeResolution));
        LW_SERIALIZE_CHECK(stream.serializeQuantized(cosOuter, kConeMin, kConeMax, kConeResolution));
        if constexpr (Stream::isReading) light.cosInner = cosInner, light.cosOuter = cosOuter;
    }
    return true;
}

// Id of delta i given the previous id: first delta a varint of the id; later ones 1 bit "previous + 1",
// else a varint of (id - previous - 2). Ids are strictly increasing, so every gap is >= 0.
template <class Stream>
bool serializeDeltaId(Stream& stream, uint32_t& id, bool first, uint32_t previous) {
    if (first) {
        uint64_t v = id;
        LW_SERIALIZE_CHECK(stream.serializeVarint(v));
        if (v > UINT32_MAX) return false;
        if constexpr (Stream::isReading) id = static_cast<uint32_t>(v);
        return true;
    }
    if constexpr (Stream::isWriting) {
        if (id <= previous) return false;  // unsorted or duplicate: caller bug
    } else {
        if (previous == UINT32_MAX) return false;  // no id can follow
    }
    bool dense = id == previous + 1;
    LW_SERIALIZE_CHECK(stream.serializeBool(dense));
    if (dense) {
        if constexpr (Stream::isReading) id = previous + 1;
        return true;
    }
    uint64_t gap = uint64_t{id} - previous - 2;
    LW_SERIALIZE_CHECK(stream.serializeVarint(gap));
    // A 64-bit gap could wrap the sum below back to `previous` or under it: a duplicate or unsorted id.
    if (gap > UINT32_MAX) return false;
    const uint64_t value = uint64_t{previous} + 2 + gap;
    if (value > UINT32_MAX) return false;
    if constexpr (Stream::isReading) id = static_cast<uint32_t>(value);
    return true;
}

// Compact layout: the gap after "previous + 1" in a 2-bit class of 1, 4 or 12 bits, or a varint.
// Most gaps are one or two paths that missed (gap 0 or 1); a jump to the next light's ids is large.
uint32_t gapClass(uint64_t gap) { return gap < 2u ? 0u : gap < 16u ? 1u : gap < 4096u ? 2u : 3u; }
constexpr int kGapClassBits[3] = {1, 4, 12};

template <class Stream>
bool serializeCompactDeltaId(Stream& stream, uint32_t& id, bool first, uint32_t previous) {
    if (first) return serializeDeltaId(stream, id, true, previous);
    if constexpr (Stream::isWriting) {
        if (id <= previous) return false;
    } else {
        if (previous == UINT32_MAX) return false;
    }
    bool dense = id == previous + 1;
    LW_SERIALIZE_CHECK(stream.serializeBool(dense));
    if (dense) {
        if constexpr (Stream::isReading) id = previous + 1;
        return true;
    }
    uint64_t gap = uint64_t{id} - previous - 2;
    uint32_t cls = gapClass(gap);
    LW_SERIALIZE_CHECK(stream.serializeBits(cls, 2));
    if (cls < 3) {
        uint32_t g = static_cast<uint32_t>(gap);
        LW_SERIALIZE_CHECK(stream.serializeBits(g, kGapClassBits[cls]));
        gap = g;
    } else {
        LW_SERIALIZE_CHECK(stream.serializeVarint(gap));
    }
    if (gapClass(gap) != cls) return false;  // one encoding per id
    if (gap > UINT32_MAX) return false;  // as in serializeDeltaId: the sum must not wrap
    const uint64_t value = uint64_t{previous} + 2 + gap;
    if (value > UINT32_MAX) return false;
    if constexpr (Stream::isReading) id = static_cast<uint32_t>(value);
    return true;
}

// The fields of the short mask form, in its bit order: position delta, direction, intensity, range.
constexpr uint32_t kCommonDeltaFields = FieldPositionDelta | FieldDirection | FieldIntensity | FieldRange;
constexpr uint32_t kCommonFieldOrder[4] = {FieldPositionDelta, FieldDirection, FieldIntensity, FieldRange};
uint32_t commonBitsOf(uint32_t mask) {
    uint32_t bits = 0;
    for (uint32_t i = 0; i < 4; ++i)
        if (mask & kCommonFieldOrder[i]) bits |= 1u << i;
    return bits;
}
uint32_t maskOfCommonBits(uint32_t bits) {
    uint32_t mask = 0;
    for (uint32_t i = 0; i < 4; ++i)
        if (bits & (1u << i)) mask |= kCommonFieldOrder[i];
    return mask;
}

// The shape of a delta in the compact layout: its mask and which fields are code changes.
struct DeltaShape {
    uint32_t mask = 0;
    uint32_t codeDeltas = 0;
    bool operator==(const DeltaShape&) const = default;
};

// What the compact layout remembers from the deltas before, within one update (or part): the two
// most recent distinct shapes and position deltas, most recent first. A light moving parallel to a
// surface moves its VPLs on that surface by the very same code delta (the hit points translate with
// it); those VPLs and the ones it moves otherwise interleave in id order, so the last two cover both.
struct CompactState {
    std::array<DeltaShape, 2> shapes{};  // the two most recent distinct shapes, most recent first
    uint32_t shapeCount = 0;
    std::array<PositionCodeDelta, 2> recent{};
    uint32_t recentCount = 0;
    void remember(const PositionCodeDelta& d, uint32_t hitIndex) {
        if (hitIndex < recentCount) {
            if (hitIndex == 1) std::swap(recent[0], recent[1]);
            return;
        }
        recent[1] = recent[0];
        recent[0] = d;
        recentCount = std::min<uint32_t>(recentCount + 1, 2);
    }
};

template <class Stream>
bool serializeCompactPositionDelta(Stream& stream, PositionCodeDelta& delta, CompactState& state) {
    uint32_t index = 0;
    while (index < state.recentCount && !(state.recent[index] == delta)) ++index;
    bool recent = index < state.recentCount;
    LW_SERIALIZE_CHECK(stream.serializeBool(recent));
    if (recent) {
        LW_SERIALIZE_CHECK(stream.serializeBits(index, 1));
        if (index >= state.recentCount) return false;
        if constexpr (Stream::isReading) delta = state.recent[index];
    } else {
        LW_SERIALIZE_CHECK(serializeCodeDeltas(stream, delta));
        if constexpr (Stream::isReading) {
            for (uint32_t i = 0; i < state.recentCount; ++i)
                if (state.recent[i] == delta) return false;  // must have been sent as a repeat: one encoding
        }
        index = state.recentCount;  // a miss
    }
    state.remember(delta, recent ? index : 2);
    return true;
}

template <class Stream>
bool serializeDelta(Stream& stream, LightDelta& delta, bool first, uint32_t previousId, CompactState& state, bool compact,
                    const QuantizationContext& ctx) {
    DeltaShape shape{delta.mask, delta.codeDeltas};
    if (compact) {
        LW_SERIALIZE_CHECK(serializeCompactDeltaId(stream, delta.id, first, previousId));
        // "1" and 1 bit: one of the last two shapes (0: the most recent); "0": a new shape follows.
        const bool isLast = state.shapeCount > 0 && shape == state.shapes[0];
        const bool isSecond = !isLast && state.shapeCount > 1 && shape == state.shapes[1];
        bool known = isLast || isSecond;
        LW_SERIALIZE_CHECK(stream.serializeBool(known));
        bool second = isSecond;
        if (known) LW_SERIALIZE_CHECK(stream.serializeBool(second));
        if (known) {
            const uint32_t index = second ? 1 : 0;
            if (index >= state.shapeCount) return false;
            shape = state.shapes[index];
            if (index == 1) std::swap(state.shapes[0], state.shapes[1]);
        } else {
            // A moving light's deltas use only these four fields: 1 + 4 bits instead of 1 + 8.
            bool common = shape.mask != 0 && (shape.mask & ~kCommonDeltaFields) == 0;
            LW_SERIALIZE_CHECK(stream.serializeBool(common));
            if (common) {
                uint32_t bits = commonBitsOf(shape.mask);
                LW_SERIALIZE_CHECK(stream.serializeBits(bits, 4));
                if constexpr (Stream::isReading) shape.mask = maskOfCommonBits(bits);
            } else {
                LW_SERIALIZE_CHECK(stream.serializeBits(shape.mask, 8));
            }
            if (!isValidMask(shape.mask)) return false;
            // One encoding per shape: a non-empty mask the short form holds must use it.
            const bool fitsCommon = shape.mask != 0 && (shape.mask & ~kCommonDeltaFields) == 0;
            if (fitsCommon != common) return false;
            if constexpr (Stream::isWriting) {
                if ((shape.codeDeltas & ~(shape.mask & kCodeDeltaFields)) != 0) return false;  // caller bug
            }
            for (uint32_t field : {uint32_t{FieldDirection}, uint32_t{FieldIntensity}, uint32_t{FieldRange}}) {
                if (!(shape.mask & field)) continue;
                bool asDelta = (shape.codeDeltas & field) != 0;
                LW_SERIALIZE_CHECK(stream.serializeBool(asDelta));
                if constexpr (Stream::isReading) shape.codeDeltas = asDelta ? (shape.codeDeltas | field) : (shape.codeDeltas & ~field);
            }
            if constexpr (Stream::isReading) {
                shape.codeDeltas &= shape.mask;
                for (uint32_t i = 0; i < state.shapeCount; ++i)
                    if (state.shapes[i] == shape) return false;  // must have been sent as a repeat: one encoding
            }
            state.shapes[1] = state.shapes[0];
            state.shapes[0] = shape;
            state.shapeCount = std::min<uint32_t>(state.shapeCount + 1, 2);
        }
    } else {
        if (delta.codeDeltas != 0) return false;  // code changes exist only in the compact layout
        LW_SERIALIZE_CHECK(serializeDeltaId(stream, delta.id, first, previousId));
        LW_SERIALIZE_CHECK(stream.serializeBits(shape.mask, 8));
        if (!isValidMask(shape.mask)) return false;
    }
    const uint32_t mask = shape.mask;
    if constexpr (Stream::isReading) {
        delta.mask = static_cast<uint8_t>(mask);
        delta.codeDeltas = static_cast<uint8_t>(shape.codeDeltas);
        delta.value = lw::Light{};
        delta.value.id = delta.id;
    }
    LW_SERIALIZE_CHECK(serializeLightFields(stream, mask, shape.codeDeltas, delta, ctx));
    if ((mask & FieldPositionDelta) && compact) {
        if constexpr (Stream::isReading) {
            LW_SERIALIZE_CHECK(serializeCompactPositionDelta(stream, delta.positionDelta, state));
        } else {
            PositionCodeDelta copy = delta.positionDelta;
            LW_SERIALIZE_CHECK(serializeCompactPositionDelta(stream, copy, state));
        }
    } else if (mask & FieldPositionDelta) {
        if constexpr (Stream::isReading) {
            LW_SERIALIZE_CHECK(serializePositionDelta(stream, delta.positionDelta));
        } else {
            PositionCodeDelta copy = delta.positionDelta;
            LW_SERIALIZE_CHECK(serializePositionDelta(stream, copy));
        }
    }
    return true;
}

}  // namespace

template <class Stream>
bool LightUpdate::serialize(Stream& stream, const QuantizationContext& ctx) {
    LW_SERIALIZE_CHECK(stream.serializeVarint(baseVersion));
    LW_SERIALIZE_CHECK(stream.serializeVarint(version));
    if (baseVersion != 0 && version <= baseVersion) return false;

    uint64_t count = deltas.size();
    LW_SERIALIZE_CHECK(stream.serializeVarint(count));
    if (count > kMaxDeltasPerUpdate) return false;

    if constexpr (Stream::isReading) {
        // Hostile counts die here, before any allocation.
        if (count > stream.bitsRemaining() / (compact ? kMinCompactLightDeltaBits : kMinLightDeltaBits)) return false;
        deltas.clear();
        deltas.resize(static_cast<size_t>(count));
        uint32_t previous = 0;
        CompactState state;
        for (size_t i = 0; i < deltas.size(); ++i) {
            LW_SERIALIZE_CHECK(serializeDelta(stream, deltas[i], i == 0, previous, state, compact, ctx));
            previous = deltas[i].id;
        }
    } else {
        // Write in id order without touching the message: usually it is already sorted.
        const auto byId = [this](size_t a, size_t b) { return deltas[a].id < deltas[b].id; };
        std::vector<size_t> order;
        const bool sorted = std::adjacent_find(deltas.begin(), deltas.end(), [](const LightDelta& a, const LightDelta& b) {
                                return a.id >= b.id;
                            }) == deltas.end();
        if (!sorted) {
            order.resize(deltas.size());
            std::iota(order.begin(), order.end(), size_t{0});
            std::sort(order.begin(), order.end(), byId);
        }
        uint32_t previous = 0;
        CompactState state;
        for (size_t i = 0; i < deltas.size(); ++i) {
            LightDelta& delta = deltas[sorted ? i : order[i]];
            if (delta.value.id != delta.id) return false;  // the documented invariant; catches stale copies
            LW_SERIALIZE_CHECK(serializeDelta(stream, delta, i == 0, previous, state, compact, ctx));
            previous = delta.id;
        }
    }
    return true;
}

template <class Stream>
bool LightUpdatePart::serialize(Stream& stream, const QuantizationContext& ctx) {
    uint64_t p = part, n = partCount;
    LW_SERIALIZE_CHECK(stream.serializeVarint(p));
    LW_SERIALIZE_CHECK(stream.serializeVarint(n));
    if (n < 1 || n > kMaxUpdateParts || p >= n) return false;
    if constexpr (Stream::isReading) part = static_cast<uint32_t>(p), partCount = static_cast<uint32_t>(n);
    return update.serialize(stream, ctx);
}

size_t safeDeltasPerPart(bool compact) {
    // 200 bits cover the part and update headers (4 varints of 64 bits at most are 320: keep margin).
    return (size_t{kMaxFrameBytes} * 8 - 512) / static_cast<size_t>(compact ? kMaxCompactLightDeltaBits : kMaxLightDeltaBits);
}

std::vector<LightUpdatePart> splitUpdate(LightUpdate update, size_t maxDeltasPerPart) {
    std::sort(update.deltas.begin(), update.deltas.end(), [](const LightDelta& a, const LightDelta& b) { return a.id < b.id; });
    maxDeltasPerPart = std::max<size_t>(maxDeltasPerPart, 1);
    const size_t parts = std::max<size_t>(1, (update.deltas.size() + maxDeltasPerPart - 1) / maxDeltasPerPart);
    std::vector<LightUpdatePart> out(parts);
    for (size_t i = 0; i < parts; ++i) {
        out[i].part = static_cast<uint32_t>(i);
        out[i].partCount = static_cast<uint32_t>(parts);
        out[i].update.baseVersion = update.baseVersion;
        out[i].update.version = update.version;
        out[i].update.compact = update.compact;
        const size_t begin = i * maxDeltasPerPart, end = std::min(update.deltas.size(), begin + maxDeltasPerPart);
        out[i].update.deltas.assign(update.deltas.begin() + static_cast<std::ptrdiff_t>(begin),
                                    update.deltas.begin() + static_cast<std::ptrdiff_t>(end));
    }
    return out;
}

PositionCodeDelta positionCodeDelta(PositionCode from, PositionCode to) {
    // Modulo 2^16: every pair of codes has a delta in int16, and applying it wraps back exactly.
    return {static_cast<int16_t>(static_cast<uint16_t>(to.x - from.x)), static_cast<int16_t>(static_cast<uint16_t>(to.y - from.y)),
            static_cast<int16_t>(static_cast<uint16_t>(to.z - from.z))};
}

PositionCode applyPositionCodeDelta(PositionCode from, const PositionCodeDelta& d) {
    return {static_cast<uint16_t>(from.x + static_cast<uint16_t>(d[0])), static_cast<uint16_t>(from.y + static_cast<uint16_t>(d[1])),
            static_cast<uint16_t>(from.z + static_cast<uint16_t>(d[2]))};
}

int codeDeltaBits(int16_t delta) { return 2 + 4 * static_cast<int>(deltaClass(zigzag16(delta)) + 1); }

int positionDeltaBits(const PositionCodeDelta& delta) {
    int bits = 0;
    for (int16_t v : delta) bits += 2 + 4 * static_cast<int>(deltaClass(zigzag16(v)) + 1);
    return bits;
}

lw::Light applyDelta(const lw::Light& old, const LightDelta& delta, const QuantizationContext& ctx) {
    lw::Light light = applyDelta(old, delta);
    if ((delta.mask & FieldPositionDelta) && !(delta.mask & FieldRemoved)) {
        // The receiver's position is a decoded code, and decode -> encode is exact (quantize_test), so
        // the code the sender's delta starts from is recovered without storing codes.
        const PositionCode from = encodePosition(old.position, ctx.sceneBounds);
        light.position = decodePosition(applyPositionCodeDelta(from, delta.positionDelta), ctx.sceneBounds);
    }
    return light;
}

lw::Light applyDelta(const lw::Light& old, const LightDelta& delta) {
    lw::Light light = old;
    light.id = delta.id;
    if (delta.mask & FieldRemoved) return light;
    const lw::Light& v = delta.value;
    if (delta.mask & FieldType) light.type = v.type;
    if (delta.mask & FieldPosition) light.position = v.position;
    if (delta.mask & FieldDirection) {
        if (delta.codeDeltas & FieldDirection) {
            // The held direction re-encodes to the code it was sent as (quantize.h); clamping only
            // matters for a hostile sender.
            const OctCode from = encodeOctahedral(old.direction, kDirectionBitsPerAxis);
            const auto step = [](uint32_t code, int16_t d) {
                return static_cast<uint32_t>(std::clamp<int64_t>(int64_t{code} + d, 0, octMaxCode(kDirectionBitsPerAxis)));
            };
            light.direction = decodeOctahedral(OctCode{step(from.u, delta.directionDelta[0]), step(from.v, delta.directionDelta[1])},
                                               kDirectionBitsPerAxis);
        } else {
            light.direction = v.direction;
        }
    }
    if (delta.mask & FieldIntensity) {
        if (delta.codeDeltas & FieldIntensity) {
            // Mantissas change, the shared exponent stays (RGB9E5: r | g << 9 | b << 18 | e << 27).
            const uint32_t from = encodeRgb9e5(old.intensity);
            uint32_t code = from & (0x1fu << 27);
            for (int c = 0; c < 3; ++c) {
                const int64_t m = int64_t{(from >> (9 * c)) & 0x1ffu} + delta.intensityDelta[static_cast<size_t>(c)];
                code |= static_cast<uint32_t>(std::clamp<int64_t>(m, 0, 0x1ff)) << (9 * c);
            }
            light.intensity = decodeRgb9e5(code);
        } else {
            light.intensity = v.intensity;
        }
    }
    if (delta.mask & FieldRange) {
        if (delta.codeDeltas & FieldRange) {
            const uint16_t from = encodeRange(old.rangeMeters);
            light.rangeMeters = decodeRange(static_cast<uint16_t>(from + static_cast<uint16_t>(delta.rangeDelta)));
        } else {
            light.rangeMeters = v.rangeMeters;
        }
    }
    if (delta.mask & FieldCone) light.cosInner = v.cosInner, light.cosOuter = v.cosOuter;
    return light;
}

uint8_t diffMask(const lw::Light& a, const lw::Light& b, const QuantizationContext& ctx) {
    uint8_t mask = 0;
    if (a.type != b.type) mask |= FieldType;
    if (!(encodePosition(a.position, ctx.sceneBounds) == encodePosition(b.position, ctx.sceneBounds))) {
        mask |= FieldPosition;
    }
    if (!(encodeOctahedral(a.direction, kDirectionBitsPerAxis) == encodeOctahedral(b.direction, kDirectionBitsPerAxis))) {
        mask |= FieldDirection;
    }
    if (encodeRgb9e5(a.intensity) != encodeRgb9e5(b.intensity)) mask |= FieldIntensity;
    if (encodeRange(a.rangeMeters) != encodeRange(b.rangeMeters)) mask |= FieldRange;
    if (encodeCone(a.cosInner) != encodeCone(b.cosInner) || encodeCone(a.cosOuter) != encodeCone(b.cosOuter)) {
        mask |= FieldCone;
    }
    return mask;
}

lw::Light quantized(const lw::Light& light, const QuantizationContext& ctx) {
    lw::Light q = light;
    q.position = decodePosition(encodePosition(light.position, ctx.sceneBounds), ctx.sceneBounds);
    q.direction = decodeOctahedral(encodeOctahedral(light.direction, kDirectionBitsPerAxis), kDirectionBitsPerAxis);
    q.intensity = decodeRgb9e5(encodeRgb9e5(light.intensity));
    q.rangeMeters = decodeRange(encodeRange(light.rangeMeters));
    q.cosInner = decodeCone(encodeCone(light.cosInner));
    q.cosOuter = decodeCone(encodeCone(light.cosOuter));
    return q;
}

// --- the three streams ---------------------------------------------------------------------------------------

#define LW_INSTANTIATE_SERIALIZE(Message)                                                  \
    template bool Message::serialize<WriteStream>(WriteStream&, const QuantizationContext&); \
    template bool Message::serialize<ReadStream>(ReadStream&, const QuantizationContext&);   \
    template bool Message::serialize<MeasureStream>(MeasureStream&, const QuantizationContext&);

LW_INSTANTIATE_SERIALIZE(Hello)
LW_INSTANTIATE_SERIALIZE(Welcome)
LW_INSTANTIATE_SERIALIZE(ErrorMessage)
LW_INSTANTIATE_SERIALIZE(Ack)
LW_INSTANTIATE_SERIALIZE(KeepAlive)
LW_INSTANTIATE_SERIALIZE(LightUpdate)
LW_INSTANTIATE_SERIALIZE(LightUpdatePart)

#undef LW_INSTANTIATE_SERIALIZE

}  // namespace lw::protocol
