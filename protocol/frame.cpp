#include "protocol/frame.h"

#include <algorithm>
#include <cstdio>

#include <zstd.h>

namespace lw::protocol {

namespace {
// First body allocation; later ones double, capped at the announced length.
constexpr size_t kInitialBodyCapacity = 4096;
}  // namespace

void FrameReader::fail(ErrorCode code, std::string text) {
    error_ = code;
    errorText_ = std::move(text);
    headerHave_ = 0;
    body_ = {};
}

bool FrameReader::parseHeader() {
    length_ = uint32_t{header_[0]} | uint32_t{header_[1]} << 8 | uint32_t{header_[2]} << 16 |
              uint32_t{header_[3]} << 24;
    const uint8_t typeByte = header_[4];
    char text[160];
    const uint32_t limit = std::min(limits_.maxPayloadBytes, kMaxFrameBytes);
    if (length_ > limit) {
        std::snprintf(text, sizeof text, "frame payload length %u exceeds the limit of %u bytes", length_, limit);
        fail(ErrorCode::FrameTooLarge, text);
        return false;
    }
    compressed_ = (typeByte & kFrameFlagZstd) != 0;
    if (compressed_ && !limits_.allowZstd) {
        std::snprintf(text, sizeof text,
                      "frame type byte 0x%02x has the zstd flag (bit 7) set, but compression was not negotiated",
                      typeByte);
        fail(ErrorCode::MalformedFrame, text);
        return false;
    }
    const uint8_t type = typeByte & kFrameTypeMask;
    if (!isKnownMessageType(type)) {
        std::snprintf(text, sizeof text, "unknown message type %u (expected 1..9)", type);
        fail(ErrorCode::MalformedFrame, text);
        return false;
    }
    type_ = static_cast<MessageType>(type);
    return true;
}

bool FrameReader::finishFrame() {
    if (!compressed_) {
        ready_.push_back(Frame{type_, std::move(body_)});
        return true;
    }
    const uint32_t limit = std::min(limits_.maxPayloadBytes, kMaxFrameBytes);
    const unsigned long long size = ZSTD_getFrameContentSize(body_.data(), body_.size());
    char text[160];
    if (size == ZSTD_CONTENTSIZE_ERROR || size == ZSTD_CONTENTSIZE_UNKNOWN) {
        fail(ErrorCode::MalformedFrame, "zstd frame without a valid content size");
        return false;
    }
    if (size > limit) {
        std::snprintf(text, sizeof text, "zstd frame decompresses to %llu bytes, over the limit of %u", size, limit);
        fail(ErrorCode::FrameTooLarge, text);
        return false;
    }
    std::vector<uint8_t> out(static_cast<size_t>(size));
    const size_t got = ZSTD_decompress(out.data(), out.size(), body_.data(), body_.size());
    if (ZSTD_isError(got) || got != out.size()) {
        std::snprintf(text, sizeof text, "zstd payload does not decompress: %s",
                      ZSTD_isError(got) ? ZSTD_getErrorName(got) : "size differs from its header");
        fail(ErrorCode::MalformedFrame, text);
        return false;
    }
    ready_.push_back(Frame{type_, std::move(out)});
    return true;
}

bool decodePayload(std::span<const uint8_t> payload, bool compact, LightUpdate& out, const QuantizationContext& ctx) {
    ReadStream stream(payload);
    LightUpdate message;
    message.compact = compact;
    if (!message.serialize(stream, ctx) || !stream.atEndWithZeroPadding()) return false;
    out = std::move(message);
    return true;
}

bool decodePayload(std::span<const uint8_t> payload, bool compact, LightUpdatePart& out, const QuantizationContext& ctx) {
    ReadStream stream(payload);
    LightUpdatePart message;
    message.update.compact = compact;
    if (!message.serialize(stream, ctx) || !stream.atEndWithZeroPadding()) return false;
    out = std::move(message);
    return true;
}

bool compressFrame(std::vector<uint8_t>& frame, size_t thresholdBytes, int level) {
    if (frame.size() < kFrameHeaderBytes || (frame[4] & kFrameFlagZstd)) return false;
    const size_t payload = frame.size() - kFrameHeaderBytes;
    if (payload < thresholdBytes) return false;
    std::vector<uint8_t> out(kFrameHeaderBytes + ZSTD_compressBound(payload));
    const size_t n = ZSTD_compress(out.data() + kFrameHeaderBytes, out.size() - kFrameHeaderBytes, frame.data() + kFrameHeaderBytes,
                                   payload, level);
    if (ZSTD_isError(n) || n >= payload) return false;  // only where it pays
    out.resize(kFrameHeaderBytes + n);
    for (int i = 0; i < 4; ++i) out[static_cast<size_t>(i)] = static_cast<uint8_t>(n >> (8 * i));
    out[4] = static_cast<uint8_t>(frame[4] | kFrameFlagZstd);
    frame = std::move(out);
    return true;
}

void FrameReader::feed(std::span<const uint8_t> bytes) {
    while (!bytes.empty() && error_ == ErrorCode::None) {
        if (headerHave_ < kFrameHeaderBytes) {
            const size_t n = std::min(kFrameHeaderBytes - headerHave_, bytes.size());
            std::copy_n(bytes.begin(), n, header_.begin() + static_cast<std::ptrdiff_t>(headerHave_));
            headerHave_ += n;
            bytes = bytes.subspan(n);
            if (headerHave_ < kFrameHeaderBytes) return;
            if (!parseHeader()) return;
            body_.clear();
        } else {
            const size_t n = std::min(size_t{length_} - body_.size(), bytes.size());
            const size_t needed = body_.size() + n;
            if (needed > body_.capacity()) {
                // Grow geometrically, but never past the announced length: the bound on what a peer
                // can make us hold is what it has actually sent, up to one kMaxFrameBytes frame.
                const size_t grown = std::max({needed, body_.capacity() * 2, kInitialBodyCapacity});
                body_.reserve(std::min(grown, size_t{length_}));
            }
            body_.insert(body_.end(), bytes.begin(), bytes.begin() + static_cast<std::ptrdiff_t>(n));
            bytes = bytes.subspan(n);
        }
        if (headerHave_ == kFrameHeaderBytes && body_.size() == length_) {
            if (!finishFrame()) return;
            body_ = {};
            headerHave_ = 0;
        }
    }
}

FrameReader::Status FrameReader::next(Frame& out) {
    if (!ready_.empty()) {
        out = std::move(ready_.front());
        ready_.pop_front();
        return Status::Frame;
    }
    return error_ == ErrorCode::None ? Status::NeedMore : Status::Error;
}

}  // namespace lw::protocol
