#pragma once
// Wire framing over TCP (DESIGN.md, "Protocol"), fixed forever:
//   [uint32 payloadLength, little-endian][uint8 type][payload: payloadLength bytes]
// payloadLength counts the payload only and is at most kMaxFrameBytes.
// Type byte: bits 0..6 are the MessageType; bit 7 (kFrameFlagZstd) means "payload is one zstd frame"
// and is only sent to a peer that announced kCapabilityZstd; a reader that did not ask for it rejects
// it as malformed. payloadLength then counts the compressed bytes, and the decompressed payload must
// also fit the reader's limit (its size is read from the zstd frame header before anything is
// allocated).
#include <array>
#include <cstdint>
#include <deque>
#include <span>
#include <string>
#include <vector>

#include "protocol/bitstream.h"
#include "protocol/messages.h"

namespace lw::protocol {

constexpr size_t kFrameHeaderBytes = 5;
constexpr uint8_t kFrameFlagZstd = 0x80;
constexpr uint8_t kFrameTypeMask = 0x7f;

struct Frame {
    MessageType type = MessageType::KeepAlive;
    std::vector<uint8_t> payload;
};

// Appends one frame holding `message` to `out`. Returns false (and leaves `out` as it was) when the
// message cannot be written: a string over its limit, duplicate delta ids, invalid Welcome bounds, or a
// payload over kMaxFrameBytes (split big snapshots; see kMaxLightDeltaBits).
template <class M>
bool appendFrame(std::vector<uint8_t>& out, const M& message, const QuantizationContext& ctx = {}) {
    const size_t start = out.size();
    out.resize(start + kFrameHeaderBytes, 0);
    WriteStream stream(out);
    // serialize never modifies the message on the writing path (messages.cpp).
    if (!const_cast<M&>(message).serialize(stream, ctx) || stream.bytesProcessed() > kMaxFrameBytes) {
        out.resize(start);
        return false;
    }
    const uint32_t length = static_cast<uint32_t>(out.size() - start - kFrameHeaderBytes);
    for (int i = 0; i < 4; ++i) out[start + i] = static_cast<uint8_t>(length >> (8 * i));
    out[start + 4] = static_cast<uint8_t>(frameTypeOf(message));
    return true;
}

// One frame holding `message`; empty when it cannot be written (a real frame is never empty: the
// header alone is 5 bytes).
template <class M>
std::vector<uint8_t> encodeFrame(const M& message, const QuantizationContext& ctx = {}) {
    std::vector<uint8_t> out;
    if (!appendFrame(out, message, ctx)) out.clear();
    return out;
}

// Reads a payload into `out`. False on any malformed payload: a bad field, an overrun, or trailing
// bytes beyond the final byte's zero padding. `out` is left untouched on failure. Never throws.
template <class M>
bool decodePayload(std::span<const uint8_t> payload, M& out, const QuantizationContext& ctx = {}) {
    ReadStream stream(payload);
    M message;
    if (!message.serialize(stream, ctx) || !stream.atEndWithZeroPadding()) return false;
    out = std::move(message);
    return true;
}

template <class M>
bool decode(const Frame& frame, M& out, const QuantizationContext& ctx = {}) {
    return frame.type == M::kType && decodePayload(frame.payload, out, ctx);
}
// Updates come in either layout; the frame type says which (kCapabilityFieldDeltas).
bool decodePayload(std::span<const uint8_t> payload, bool compact, LightUpdate& out, const QuantizationContext& ctx);
bool decodePayload(std::span<const uint8_t> payload, bool compact, LightUpdatePart& out, const QuantizationContext& ctx);
inline bool decode(const Frame& frame, LightUpdate& out, const QuantizationContext& ctx = {}) {
    const bool compact = frame.type == MessageType::LightUpdateCompact;
    return (compact || frame.type == MessageType::LightUpdate) && decodePayload(frame.payload, compact, out, ctx);
}
inline bool decode(const Frame& frame, LightUpdatePart& out, const QuantizationContext& ctx = {}) {
    const bool compact = frame.type == MessageType::LightUpdatePartCompact;
    return (compact || frame.type == MessageType::LightUpdatePart) && decodePayload(frame.payload, compact, out, ctx);
}

// Compresses the frame in `frame` (header + payload, as appendFrame writes it) in place when its
// payload is at least `thresholdBytes` and compression makes it smaller; returns whether it did.
// Small frames (acks, keep-alives, a moving light's delta) are left alone: zstd's ~10-byte header and
// its CPU time would cost more than they save.
constexpr size_t kDefaultZstdThresholdBytes = 512;
bool compressFrame(std::vector<uint8_t>& frame, size_t thresholdBytes = kDefaultZstdThresholdBytes, int level = 1);

struct FrameReaderLimits {
    // The largest payload accepted; a server reading clients uses far less than kMaxFrameBytes (a
    // client only ever sends Hello, Ack and KeepAlive, each under 400 bytes).
    uint32_t maxPayloadBytes = kMaxFrameBytes;
    bool allowZstd = false;  // accept kFrameFlagZstd (only after announcing kCapabilityZstd)
};

// Splits a byte stream into frames. Headers are checked as soon as their 5 bytes arrive, so an
// oversized length, an unknown type or the compression bit is an error before any body is buffered.
// The partial frame it holds is at most kFrameHeaderBytes + kMaxFrameBytes, and its buffer only grows as
// body bytes actually arrive (a peer that announces 4 MiB and sends 10 bytes costs ~10 bytes).
// Completed frames wait in a queue until next() takes them: call next() until NeedMore after each
// feed() to keep memory at one frame. After an error, frames completed before it are still returned,
// then Error forever; further input is ignored.
class FrameReader {
public:
    enum class Status { NeedMore, Frame, Error };

    FrameReader() = default;
    explicit FrameReader(FrameReaderLimits limits) : limits_(limits) {}
    void setLimits(FrameReaderLimits limits) { limits_ = limits; }

    void feed(std::span<const uint8_t> bytes);
    Status next(Frame& out);

    ErrorCode error() const { return error_; }
    std::string errorText() const { return errorText_; }
    // Bytes held for the frame in progress (header + body so far); for tests and metrics.
    size_t partialBytes() const { return headerHave_ + body_.size(); }
    size_t partialCapacity() const { return body_.capacity(); }

private:
    void fail(ErrorCode code, std::string text);
    bool parseHeader();
    bool finishFrame();

    FrameReaderLimits limits_;
    bool compressed_ = false;

    std::array<uint8_t, kFrameHeaderBytes> header_{};
    size_t headerHave_ = 0;
    uint32_t length_ = 0;
    MessageType type_ = MessageType::KeepAlive;
    std::vector<uint8_t> body_;
    std::deque<Frame> ready_;
    ErrorCode error_ = ErrorCode::None;
    std::string errorText_;
};

}  // namespace lw::protocol
