#pragma once
// The protocol's messages (DESIGN.md, "Protocol"). Each has ONE serialize function for write, read and
// measure (defined in messages.cpp and instantiated there for the three streams). A reader re-checks
// every range and size: the bytes come from the network and may be hostile.
//
// Compatibility rules, forever: the frame header (frame.h), Hello's first 48 bits (magic, version) and
// the ErrorMessage layout never change, so any two versions can say "version mismatch" to each other.
// Everything else may change with kProtocolVersion.
#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "protocol/bitstream.h"
#include "protocol/quantize.h"
#include "shared/light.h"

namespace lw::protocol {

constexpr uint32_t kMagic = 0x5249574C;  // bytes "LWIR" when written little-endian
constexpr uint16_t kProtocolVersion = 1;
constexpr uint32_t kMaxFrameBytes = 4u << 20;  // payload limit; a 4096-VPL snapshot is ~67 KiB

constexpr uint32_t kMaxAuthTokenLength = 256;
constexpr uint32_t kMaxClientNameLength = 64;
constexpr uint32_t kMaxServerNameLength = 64;
constexpr uint32_t kMaxErrorTextLength = 512;
// Hello.capabilities: what this client can decode beyond version 1's base format. A server uses a
// feature only for clients that announce it, so adding one never changes existing golden bytes.
constexpr uint32_t kCapabilityZstd = 1u << 0;           // frames may carry kFrameFlagZstd (frame.h)
constexpr uint32_t kCapabilityPositionDelta = 1u << 1;  // deltas may carry FieldPositionDelta
constexpr uint32_t kCapabilityMultipart = 1u << 2;      // updates may come as LightUpdatePart frames
// Updates may come in the compact layout (MessageType::LightUpdateCompact / LightUpdatePartCompact):
// repeated masks, short id gaps, and direction, intensity and range as changes of their codes.
constexpr uint32_t kCapabilityFieldDeltas = 1u << 3;
constexpr uint32_t kKnownCapabilities = kCapabilityZstd | kCapabilityPositionDelta | kCapabilityMultipart | kCapabilityFieldDeltas;

enum class MessageType : uint8_t {
    Hello = 1,
    Welcome = 2,
    LightUpdate = 3,
    Ack = 4,
    KeepAlive = 5,
    Error = 6,
    LightUpdatePart = 7,  // kCapabilityMultipart: one part of an update too large for one frame
    // kCapabilityFieldDeltas: the same messages in the compact delta layout (LightUpdate::compact). A
    // type of its own, so a frame says which layout it holds and an older peer never meets it.
    LightUpdateCompact = 8,
    LightUpdatePartCompact = 9,
};
const char* toString(MessageType type);
bool isKnownMessageType(uint8_t type);

enum class ErrorCode : uint16_t {
    None = 0,
    BadMagic = 1,
    VersionMismatch = 2,
    Unauthorized = 3,
    MalformedFrame = 4,
    FrameTooLarge = 5,
    TooManyClients = 6,
    RateLimited = 7,
    SlowClient = 8,
    ServerShutdown = 9,
    Internal = 10,
    Timeout = 11,  // the peer sent nothing for too long (half-open connection)
};
const char* toString(ErrorCode code);  // "unknown" for codes a newer peer may send

// Client -> server, first frame. magic and version are fixed 32/16-bit fields at the front so a server
// can tell "another version" from "not lightwire at all" before parsing the rest (checkHelloPreamble).
struct Hello {
    static constexpr MessageType kType = MessageType::Hello;
    uint32_t magic = kMagic;
    uint16_t version = kProtocolVersion;
    uint32_t lightBudget = 0;              // most lights the client wants; 0 = unlimited
    uint32_t bandwidthBytesPerSecond = 0;  // 0 = unlimited
    uint32_t capabilities = 0;             // kCapability* bits
    std::string authToken;                 // at most kMaxAuthTokenLength bytes
    std::string clientName;                // at most kMaxClientNameLength bytes

    template <class Stream>
    bool serialize(Stream& stream, const QuantizationContext& ctx);
    bool operator==(const Hello&) const = default;
};

// Reads only Hello's fixed preamble from a Hello payload: None when magic and version match this build,
// else BadMagic, VersionMismatch, or MalformedFrame (fewer than 6 bytes).
ErrorCode checkHelloPreamble(std::span<const uint8_t> helloPayload);

// Server -> client, answer to Hello. sceneBounds is the QuantizationContext for every LightUpdate that
// follows; a reader rejects bounds that are not finite with min <= max.
struct Welcome {
    static constexpr MessageType kType = MessageType::Welcome;
    uint16_t version = kProtocolVersion;
    Bounds sceneBounds;
    uint64_t sceneHash = 0;
    uint32_t tickHz = 0;
    std::string serverName;  // at most kMaxServerNameLength bytes

    template <class Stream>
    bool serialize(Stream& stream, const QuantizationContext& ctx);
    bool operator==(const Welcome&) const = default;
};

// Either direction, just before closing. Codes outside ErrorCode are accepted (a newer peer's reason
// must still reach the log) and print as "unknown".
struct ErrorMessage {
    static constexpr MessageType kType = MessageType::Error;
    ErrorCode code = ErrorCode::None;
    std::string text;  // at most kMaxErrorTextLength bytes

    template <class Stream>
    bool serialize(Stream& stream, const QuantizationContext& ctx);
    bool operator==(const ErrorMessage&) const = default;
};

// Client -> server: "I have applied every update up to `version`; send the next one" (flow control).
struct Ack {
    static constexpr MessageType kType = MessageType::Ack;
    uint64_t version = 0;

    template <class Stream>
    bool serialize(Stream& stream, const QuantizationContext& ctx);
    bool operator==(const Ack&) const = default;
};

// Server -> client when nothing changed, so a static scene costs only these.
struct KeepAlive {
    static constexpr MessageType kType = MessageType::KeepAlive;
    uint64_t serverTimeMicros = 0;

    template <class Stream>
    bool serialize(Stream& stream, const QuantizationContext& ctx);
    bool operator==(const KeepAlive&) const = default;
};

// --- light deltas --------------------------------------------------------------------------------------

enum FieldMask : uint8_t {
    FieldType = 1,
    FieldPosition = 2,
    FieldDirection = 4,
    FieldIntensity = 8,
    FieldRange = 16,
    FieldCone = 32,  // cosInner and cosOuter together
    // kCapabilityPositionDelta: the position as a change of the 16-bit codes from the position the
    // receiver holds (never together with FieldPosition). A small motion costs ~18 bits, not 48.
    FieldPositionDelta = 64,
    FieldRemoved = 128,  // alone: the light is gone; no other bit may be set with it
};
constexpr uint8_t kAllFields = FieldType | FieldPosition | FieldDirection | FieldIntensity | FieldRange | FieldCone;

// The fields a light of this type uses: what a snapshot must send for a receiver that starts from
// lw::Light{} to shade it exactly as the sender does.
uint8_t fieldsUsedBy(LightType type);

// Field layout on the wire, in this order, each only when its mask bit is set:
//   type      2 bits                 LightType
//   position  3 x 16 bits            encodePosition in QuantizationContext::sceneBounds
//   direction 2 x 12 bits            octahedral, <= octMaxAngularErrorRadians(12) = 1.04e-3 rad
//   intensity 32 bits                RGB9E5, <= rgb9e5MaxAbsError (0.2 % of the brightest channel)
//   range     16 bits                log in [1e-4, 1e6] m, relative error <= kRangeMaxRelativeError
//   cone      2 x 14 bits            cosInner, cosOuter in [-1, 1] at 1/4096
//   position delta  3 x (2 + 4..16)  per axis a 2-bit class c, then zigzag(d) in 4 (c + 1) bits, d the
//                                    change of that axis's position code modulo 2^16 as int16; c is the
//                                    smallest class that holds the value (a reader rejects any other),
//                                    so each delta has one encoding. The result is exact: the receiver
//                                    lands on the very code the sender holds.
constexpr int kDirectionBitsPerAxis = 12;

// Position code change per axis (new - old modulo 2^16, as int16); meaningful with FieldPositionDelta.
using PositionCodeDelta = std::array<int16_t, 3>;
PositionCodeDelta positionCodeDelta(PositionCode from, PositionCode to);
PositionCode applyPositionCodeDelta(PositionCode from, const PositionCodeDelta& delta);
int positionDeltaBits(const PositionCodeDelta& delta);  // on the wire

// The compact layout (LightUpdate::compact, kCapabilityFieldDeltas) differs from the one above in
// the four places below; the field codes and their bounds are the same, so nothing is lost. Each
// update (and each part) starts with nothing remembered.
//   id    first a varint; then 1 bit "previous + 1", else a 2-bit class c and (id - previous - 2) in
//         1, 4 or 12 bits for c = 0, 1, 2, or a varint for c = 3 (the smallest class that holds it).
//         A light's VPLs have consecutive ids with gaps where a path missed or nothing changed.
//   shape (the mask and which fields are code changes): 1 bit "one of the last two shapes of this
//         update", then 1 bit which (most recent first); else 0, then 1 bit "short form" and 4 bits
//         (position delta, direction, intensity, range) when the mask holds only those, else the 8
//         mask bits, then for each of direction, intensity, range in the mask 1 bit "sent as a
//         change of its code". A repeat must be sent as one, and a mask the short form holds in it:
//         one encoding each. The VPLs of one moving light mostly change the same few fields.
//   position delta  1 bit "one of the last two of this update", then 1 bit which (most recent
//         first), else 0 and the delta as in the base layout (never one of those two).
//   code changes, each in the position delta's per-value class code (2 + 4..16 bits), in the field's
//   place, in order:
//     direction  u, v: new - old octahedral code (each in [0, octMaxCode(12)]);
//     intensity  r, g, b: new - old RGB9E5 mantissa, the exponent unchanged (else it is sent whole);
//     range      new - old 16-bit range code modulo 2^16.
//   A receiver applies them to the codes of the values it holds (decode -> encode is exact for every
//   code), so it lands on the very codes the sender holds. Results outside a field's codes are
//   clamped: only a hostile sender produces them, and it could send any valid value anyway.
using DirectionCodeDelta = std::array<int16_t, 2>;
using IntensityCodeDelta = std::array<int16_t, 3>;
constexpr uint8_t kCodeDeltaFields = FieldDirection | FieldIntensity | FieldRange;
int codeDeltaBits(int16_t delta);  // 2 + 4..16 bits on the wire

struct LightDelta {
    uint32_t id = 0;
    uint8_t mask = 0;  // FieldMask bits
    lw::Light value;   // only the masked fields are meaningful and serialized; value.id == id
    PositionCodeDelta positionDelta{};  // with FieldPositionDelta only
    // Compact layout only: the masked fields among kCodeDeltaFields that are sent as code changes
    // (their value fields are then not meaningful until applyDelta).
    uint8_t codeDeltas = 0;
    DirectionCodeDelta directionDelta{};
    IntensityCodeDelta intensityDelta{};
    int16_t rangeDelta = 0;
};

// A full VPL record (type, position, direction, intensity, range) with a dense id is 131 bits.
// The worst-case delta (sparse 32-bit id gap, every field) is kMaxLightDeltaBits; a server splitting a
// large snapshot can fit (kMaxFrameBytes * 8 - 200) / kMaxLightDeltaBits deltas in one frame safely.
// (FieldPositionDelta, at most 54 bits, replaces the 48-bit position: the bound grows by 6 bits.)
constexpr int kMaxLightDeltaBits = 1 + 40 + 8 + 2 + 54 + 24 + 32 + 16 + 28;
// The compact layout's worst case: id 3 + 40, a new long-form shape 2 + 8 + 3, type, a new position
// delta 1 + 54, and code changes of 2 x 18, 3 x 18 and 18 bits (a writer may send them even where
// whole values are shorter), cone 28.
constexpr int kMaxCompactLightDeltaBits = 43 + 13 + 2 + 55 + 36 + 54 + 18 + 28;
// A reader rejects a count above this, or above what the remaining bits could hold, before allocating.
constexpr uint64_t kMaxDeltasPerUpdate = 1u << 20;

// Server -> client. Deltas are written sorted by id (the writer sorts a copy of the order; it does not
// modify the message) and ids are gap-coded: 1 bit when id = previous + 1 (dense VPL ids), else a
// varint of the gap. Duplicate ids make the writer fail.
struct LightUpdate {
    static constexpr MessageType kType = MessageType::LightUpdate;
    uint64_t baseVersion = 0;  // the version this applies on top of; 0 = full snapshot
    uint64_t version = 0;      // > baseVersion unless baseVersion == 0
    std::vector<LightDelta> deltas;
    // Not on the wire as a field: the frame type says it (LightUpdateCompact). Code deltas need it.
    bool compact = false;

    template <class Stream>
    bool serialize(Stream& stream, const QuantizationContext& ctx);
};

// One part of an update that does not fit one frame (kMaxFrameBytes), e.g. a 1M-light snapshot. All
// parts of an update carry the same versions, parts 0..partCount-1 are sent in order, each holds a
// run of the update's deltas in id order (gap coding restarts in each part), and a receiver applies
// the update only when the last part arrived, so it never shows half a snapshot. Acked once, as a whole.
constexpr uint32_t kMaxUpdateParts = 1024;  // 4 GiB of deltas; a reader rejects more
struct LightUpdatePart {
    static constexpr MessageType kType = MessageType::LightUpdatePart;
    uint32_t part = 0;       // < partCount
    uint32_t partCount = 1;  // in [1, kMaxUpdateParts]
    LightUpdate update;      // this part's deltas, with the whole update's versions

    template <class Stream>
    bool serialize(Stream& stream, const QuantizationContext& ctx);
};

// The frame type a message goes out as: M::kType, except for updates in the compact layout.
template <class M>
MessageType frameTypeOf(const M&) {
    return M::kType;
}
inline MessageType frameTypeOf(const LightUpdate& m) { return m.compact ? MessageType::LightUpdateCompact : MessageType::LightUpdate; }
inline MessageType frameTypeOf(const LightUpdatePart& m) {
    return m.update.compact ? MessageType::LightUpdatePartCompact : MessageType::LightUpdatePart;
}

// Splits `update` into parts of at most `maxDeltasPerPart` deltas each (sorted by id first).
std::vector<LightUpdatePart> splitUpdate(LightUpdate update, size_t maxDeltasPerPart);
// Deltas per part that always fit kMaxFrameBytes, whatever the fields (kMaxLightDeltaBits per delta,
// or kMaxCompactLightDeltaBits in the compact layout).
size_t safeDeltasPerPart(bool compact = false);

// The light after applying `delta`: only the masked fields change; FieldRemoved changes nothing (the
// caller erases the light). Result id is delta.id. FieldPositionDelta needs the bounds the position
// codes live in: use the overload with the context (the two-argument one leaves the position alone).
lw::Light applyDelta(const lw::Light& old, const LightDelta& delta);
lw::Light applyDelta(const lw::Light& old, const LightDelta& delta, const QuantizationContext& ctx);

// The fields whose *quantised* values differ between a and b, so a wobble below the resolution sends
// nothing. Never sets FieldRemoved. Compare the light the receiver was last sent with the new one.
uint8_t diffMask(const lw::Light& a, const lw::Light& b, const QuantizationContext& ctx);

// What the receiver will see for `light` after a round trip with every field sent.
lw::Light quantized(const lw::Light& light, const QuantizationContext& ctx);

// Bits a message will take on the wire (payload only, before byte padding); 0 if it cannot be written.
template <class M>
size_t measureBits(const M& message, const QuantizationContext& ctx) {
    MeasureStream stream;
    // serialize does not modify the message on the writing/measuring path.
    if (!const_cast<M&>(message).serialize(stream, ctx)) return 0;
    return stream.bitsProcessed();
}

}  // namespace lw::protocol
