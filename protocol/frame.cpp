#include "protocol/frame.h"

#include <algorithm>
#include <cstdio>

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
    if (length_ > kMaxFrameBytes) {
        std::snprintf(text, sizeof text, "frame payload length %u exceeds the limit of %u bytes", length_,
                      kMaxFrameBytes);
        fail(ErrorCode::FrameTooLarge, text);
        return false;
    }
    if (typeByte & kFrameFlagZstd) {
        std::snprintf(text, sizeof text,
                      "frame type byte 0x%02x has the zstd flag (bit 7) set, but compression was not negotiated",
                      typeByte);
        fail(ErrorCode::MalformedFrame, text);
        return false;
    }
    if (!isKnownMessageType(typeByte)) {
        std::snprintf(text, sizeof text, "unknown message type %u (expected 1..6)", typeByte);
        fail(ErrorCode::MalformedFrame, text);
        return false;
    }
    type_ = static_cast<MessageType>(typeByte);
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
            ready_.push_back(Frame{type_, std::move(body_)});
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
