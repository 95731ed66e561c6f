#pragma once
// Bit-packed streams in the style of mas-bandwidth/serialize (CONVENTIONS.md): every message has ONE
// `template <class Stream> bool serialize(Stream&, ...)` that writes, reads and measures, so the three
// can never disagree about the layout.
//
// Bit order (fixed forever; the golden byte vectors in tests/protocol pin it): stream bit i lives in
// byte i / 8 at bit position i % 8, and a value's least significant bit is written first. So a stream
// is the little-endian concatenation of its fields, and byte-aligned 8/16/32-bit fields read as plain
// little-endian integers in a hex dump.
//
// ReadStream never touches memory outside its span; on any overrun or out-of-range value it sets a
// sticky error flag and returns false, and every later call returns false too. Nothing here throws.
// WriteStream also returns false (and sets its error flag) when handed a value its field cannot hold
// (string too long, integer out of range): that is a bug in the caller, reported instead of truncated.
//
// Float quantisation lives in bitstream.cpp, not inline here: the protocol library is built with
// -ffp-contract=off so float->code arithmetic gives the same bytes on every CPU, and inline header
// code would be compiled with the consumer's flags instead.
#include <bit>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <span>
#include <string>
#include <vector>

namespace lw::protocol {

// Return false from the enclosing serialize function when a stream call fails.
#define LW_SERIALIZE_CHECK(expr) \
    do {                         \
        if (!(expr)) return false; \
    } while (0)

// Bits needed to hold any value in [0, span]; 0 for span == 0.
constexpr int bitsRequired(uint64_t span) { return span == 0 ? 0 : 64 - std::countl_zero(span); }
static_assert(bitsRequired(0) == 0 && bitsRequired(1) == 1 && bitsRequired(255) == 8 && bitsRequired(256) == 9);

// A LEB128 varint in the bit stream: groups of 7 value bits + 1 continuation bit, least significant
// group first; at most 10 groups hold 64 bits. Readers reject non-minimal encodings (a last group of 0
// after the first), so every value has exactly one encoding.
constexpr int kMaxVarintGroups = 10;
constexpr int varintBits(uint64_t v) {
    int groups = 1;
    while (v >= 0x80) {
        v >>= 7;
        ++groups;
    }
    return groups * 8;
}

// serializeQuantized's code for `v` in [min, max] at `resolution`: steps = ceil((max - min) / resolution)
// codes above 0, bits = bitsRequired(steps). Writers clamp v to [min, max] (NaN writes min); the decoded
// value is min + code * (max - min) / steps, so |decoded - clamp(v)| <= (max - min) / steps / 2
// <= resolution / 2 (plus one float rounding of the result).
// Invalid parameters (NaN, min > max, resolution <= 0, or more than 2^31 steps) give valid == false
// and every stream fails on them. min == max is valid and costs 0 bits.
struct QuantizedRange {
    uint32_t steps = 0;
    int bits = 0;
    bool valid = false;
};
QuantizedRange quantizedRange(float min, float max, float resolution);
uint32_t quantizeToCode(float v, float min, float max, uint32_t steps);
float codeToQuantized(uint32_t code, float min, float max, uint32_t steps);

// ---------------------------------------------------------------------------------------------------
class WriteStream {
public:
    static constexpr bool isWriting = true;
    static constexpr bool isReading = false;
    static constexpr bool isMeasuring = false;

    // Appends to `out` after whatever it already holds (a frame header, say); bit positions and
    // align() are relative to where this stream started. Padding bits are always zero.
    explicit WriteStream(std::vector<uint8_t>& out) : out_(out), startByte_(out.size()) {}

    bool serializeBits(uint32_t& value, int bits) {
        if (error_ || bits < 1 || bits > 32) return fail();
        if (bits < 32 && (value >> bits) != 0) return fail();
        writeBits(value, bits);
        return true;
    }
    bool serializeUint64(uint64_t& value) {
        uint32_t lo = static_cast<uint32_t>(value), hi = static_cast<uint32_t>(value >> 32);
        return serializeBits(lo, 32) && serializeBits(hi, 32);
    }
    bool serializeInt(uint32_t& value, uint32_t min, uint32_t max) {
        if (error_ || min > max || value < min || value > max) return fail();
        const int bits = bitsRequired(uint64_t{max} - min);
        if (bits > 0) writeBits(value - min, bits);
        return true;
    }
    bool serializeInt(int32_t& value, int32_t min, int32_t max) {
        if (error_ || min > max || value < min || value > max) return fail();
        const uint64_t span = static_cast<uint64_t>(int64_t{max} - min);
        const int bits = bitsRequired(span);
        if (bits > 0) writeBits(static_cast<uint32_t>(int64_t{value} - min), bits);
        return true;
    }
    bool serializeBool(bool& value) {
        if (error_) return false;
        writeBits(value ? 1u : 0u, 1);
        return true;
    }
    bool serializeVarint(uint64_t& value) {
        if (error_) return false;
        uint64_t v = value;
        do {
            const uint32_t group = static_cast<uint32_t>(v & 0x7f);
            v >>= 7;
            writeBits(group | (v != 0 ? 0x80u : 0u), 8);
        } while (v != 0);
        return true;
    }
    bool serializeFloat(float& value) {
        uint32_t bits = std::bit_cast<uint32_t>(value);
        return serializeBits(bits, 32);
    }
    bool serializeQuantized(float& value, float min, float max, float resolution) {
        const QuantizedRange r = quantizedRange(min, max, resolution);
        if (error_ || !r.valid) return fail();
        if (r.bits > 0) writeBits(quantizeToCode(value, min, max, r.steps), r.bits);
        return true;
    }
    bool serializeString(std::string& value, uint32_t maxLength) {
        if (value.size() > maxLength) return fail();
        uint32_t length = static_cast<uint32_t>(value.size());
        LW_SERIALIZE_CHECK(serializeInt(length, 0, maxLength));
        return serializeBytes(reinterpret_cast<uint8_t*>(value.data()), length);
    }
    // Byte-aligned raw bytes (aligned so large blobs are a memcpy and readable in a hex dump).
    bool serializeBytes(uint8_t* data, size_t bytes) {
        LW_SERIALIZE_CHECK(align());
        if (bytes == 0) return true;
        const size_t at = startByte_ + bitPos_ / 8;
        out_.resize(at + bytes);
        std::memcpy(out_.data() + at, data, bytes);
        bitPos_ += bytes * 8;
        return true;
    }
    bool align() {
        if (error_) return false;
        bitPos_ = (bitPos_ + 7) & ~size_t{7};
        return true;
    }

    size_t bitsProcessed() const { return bitPos_; }
    size_t bytesProcessed() const { return (bitPos_ + 7) / 8; }
    bool error() const { return error_; }

private:
    bool fail() {
        error_ = true;
        return false;
    }
    // bits in [1, 32]; value already fits.
    void writeBits(uint32_t value, int bits) {
        const size_t endByte = startByte_ + (bitPos_ + bits + 7) / 8;
        if (out_.size() < endByte) out_.resize(endByte, 0);
        size_t byte = startByte_ + bitPos_ / 8;
        const int offset = static_cast<int>(bitPos_ & 7);
        uint64_t shifted = uint64_t{value} << offset;
        for (int remaining = bits + offset; remaining > 0; remaining -= 8) {
            out_[byte++] |= static_cast<uint8_t>(shifted);
            shifted >>= 8;
        }
        bitPos_ += static_cast<size_t>(bits);
    }

    std::vector<uint8_t>& out_;
    size_t startByte_;
    size_t bitPos_ = 0;
    bool error_ = false;
};

// ---------------------------------------------------------------------------------------------------
class ReadStream {
public:
    static constexpr bool isWriting = false;
    static constexpr bool isReading = true;
    static constexpr bool isMeasuring = false;

    explicit ReadStream(std::span<const uint8_t> data) : data_(data), totalBits_(data.size() * 8) {}

    bool serializeBits(uint32_t& value, int bits) {
        if (error_ || bits < 1 || bits > 32 || bitsRemaining() < static_cast<size_t>(bits)) return fail();
        value = readBits(bits);
        return true;
    }
    bool serializeUint64(uint64_t& value) {
        uint32_t lo = 0, hi = 0;
        LW_SERIALIZE_CHECK(serializeBits(lo, 32) && serializeBits(hi, 32));
        value = (uint64_t{hi} << 32) | lo;
        return true;
    }
    bool serializeInt(uint32_t& value, uint32_t min, uint32_t max) {
        if (error_ || min > max) return fail();
        const uint64_t span = uint64_t{max} - min;
        const int bits = bitsRequired(span);
        uint32_t raw = 0;
        if (bits > 0) {
            if (bitsRemaining() < static_cast<size_t>(bits)) return fail();
            raw = readBits(bits);
        }
        if (raw > span) return fail();
        value = min + raw;
        return true;
    }
    bool serializeInt(int32_t& value, int32_t min, int32_t max) {
        if (error_ || min > max) return fail();
        const uint64_t span = static_cast<uint64_t>(int64_t{max} - min);
        const int bits = bitsRequired(span);
        uint32_t raw = 0;
        if (bits > 0) {
            if (bitsRemaining() < static_cast<size_t>(bits)) return fail();
            raw = readBits(bits);
        }
        if (raw > span) return fail();
        value = static_cast<int32_t>(int64_t{min} + raw);
        return true;
    }
    bool serializeBool(bool& value) {
        uint32_t bit = 0;
        LW_SERIALIZE_CHECK(serializeBits(bit, 1));
        value = bit != 0;
        return true;
    }
    bool serializeVarint(uint64_t& value) {
        uint64_t v = 0;
        for (int group = 0; group < kMaxVarintGroups; ++group) {
            uint32_t byte = 0;
            LW_SERIALIZE_CHECK(serializeBits(byte, 8));
            const uint64_t payload = byte & 0x7f;
            // The 10th group holds bit 63 only; anything more would overflow 64 bits.
            if (group == kMaxVarintGroups - 1 && payload > 1) return fail();
            v |= payload << (7 * group);
            if ((byte & 0x80) == 0) {
                if (group > 0 && payload == 0) return fail();  // non-minimal encoding
                value = v;
                return true;
            }
        }
        return fail();  // more than 10 groups
    }
    bool serializeFloat(float& value) {
        uint32_t bits = 0;
        LW_SERIALIZE_CHECK(serializeBits(bits, 32));
        value = std::bit_cast<float>(bits);  // any pattern, NaN included: callers validate meaning
        return true;
    }
    bool serializeQuantized(float& value, float min, float max, float resolution) {
        const QuantizedRange r = quantizedRange(min, max, resolution);
        if (error_ || !r.valid) return fail();
        uint32_t code = 0;
        if (r.bits > 0) {
            LW_SERIALIZE_CHECK(serializeBits(code, r.bits));
            if (code > r.steps) return fail();
        }
        value = codeToQuantized(code, min, max, r.steps);
        return true;
    }
    bool serializeString(std::string& value, uint32_t maxLength) {
        uint32_t length = 0;
        LW_SERIALIZE_CHECK(serializeInt(length, 0, maxLength));
        LW_SERIALIZE_CHECK(align());
        // Check before allocating: a hostile length must not cost memory the bytes do not back.
        if (bitsRemaining() / 8 < length) return fail();
        value.resize(length);
        return serializeBytes(reinterpret_cast<uint8_t*>(value.data()), length);
    }
    bool serializeBytes(uint8_t* data, size_t bytes) {
        LW_SERIALIZE_CHECK(align());
        if (bitsRemaining() / 8 < bytes) return fail();
        if (bytes > 0) std::memcpy(data, data_.data() + bitPos_ / 8, bytes);
        bitPos_ += bytes * 8;
        return true;
    }
    // Skips to the next byte boundary; the skipped padding must be zero (as every writer leaves it),
    // so each message has exactly one valid encoding.
    bool align() {
        if (error_) return false;
        const size_t pad = (8 - (bitPos_ & 7)) & 7;
        if (pad == 0) return true;
        if (bitsRemaining() < pad) return fail();
        if (readBits(static_cast<int>(pad)) != 0) return fail();
        return true;
    }

    size_t bitsProcessed() const { return bitPos_; }
    size_t bytesProcessed() const { return (bitPos_ + 7) / 8; }
    size_t bitsRemaining() const { return totalBits_ - bitPos_; }
    bool error() const { return error_; }

    // True when everything after the last field is zero padding inside the last byte: the check that
    // turns trailing garbage into a malformed message. Call it once, after the last field (it consumes
    // the padding).
    bool atEndWithZeroPadding() {
        if (error_ || bitsRemaining() >= 8) return false;
        const int pad = static_cast<int>(bitsRemaining());
        return pad == 0 || readBits(pad) == 0;
    }

private:
    bool fail() {
        error_ = true;
        return false;
    }
    // bits in [1, 32]; caller has checked bitsRemaining() >= bits, so every byte read is inside data_.
    uint32_t readBits(int bits) {
        size_t byte = bitPos_ / 8;
        const int offset = static_cast<int>(bitPos_ & 7);
        uint64_t acc = 0;
        int shift = 0;
        for (int have = -offset; have < bits; have += 8) {
            acc |= uint64_t{data_[byte++]} << shift;
            shift += 8;
        }
        bitPos_ += static_cast<size_t>(bits);
        const uint64_t mask = (uint64_t{1} << bits) - 1;
        return static_cast<uint32_t>((acc >> offset) & mask);
    }

    std::span<const uint8_t> data_;
    size_t totalBits_;
    size_t bitPos_ = 0;
    bool error_ = false;
};

// ---------------------------------------------------------------------------------------------------
// Counts the bits a WriteStream would produce. It follows the *writing* path of serialize (isWriting is
// true, as in yojimbo's MeasureStream), reads the values it is given and writes nothing; it checks the
// same preconditions as WriteStream so a message that measures fine also writes fine.
class MeasureStream {
public:
    static constexpr bool isWriting = true;
    static constexpr bool isReading = false;
    static constexpr bool isMeasuring = true;

    bool serializeBits(uint32_t& value, int bits) {
        if (error_ || bits < 1 || bits > 32 || (bits < 32 && (value >> bits) != 0)) return fail();
        bits_ += static_cast<size_t>(bits);
        return true;
    }
    bool serializeUint64(uint64_t&) { return add(64); }
    bool serializeInt(uint32_t& value, uint32_t min, uint32_t max) {
        if (min > max || value < min || value > max) return fail();
        return add(bitsRequired(uint64_t{max} - min));
    }
    bool serializeInt(int32_t& value, int32_t min, int32_t max) {
        if (min > max || value < min || value > max) return fail();
        return add(bitsRequired(static_cast<uint64_t>(int64_t{max} - min)));
    }
    bool serializeBool(bool&) { return add(1); }
    bool serializeVarint(uint64_t& value) { return add(varintBits(value)); }
    bool serializeFloat(float&) { return add(32); }
    bool serializeQuantized(float&, float min, float max, float resolution) {
        const QuantizedRange r = quantizedRange(min, max, resolution);
        if (!r.valid) return fail();
        return add(r.bits);
    }
    bool serializeString(std::string& value, uint32_t maxLength) {
        if (value.size() > maxLength) return fail();
        LW_SERIALIZE_CHECK(add(bitsRequired(maxLength)));
        return serializeBytes(nullptr, value.size());
    }
    bool serializeBytes(uint8_t*, size_t bytes) {
        LW_SERIALIZE_CHECK(align());
        bits_ += bytes * 8;
        return true;
    }
    bool align() {
        if (error_) return false;
        bits_ = (bits_ + 7) & ~size_t{7};
        return true;
    }

    size_t bitsProcessed() const { return bits_; }
    size_t bytesProcessed() const { return (bits_ + 7) / 8; }
    bool error() const { return error_; }

private:
    bool add(int bits) {
        if (error_) return false;
        bits_ += static_cast<size_t>(bits);
        return true;
    }
    bool fail() {
        error_ = true;
        return false;
    }

    size_t bits_ = 0;
    bool error_ = false;
};

}  // namespace lw::protocol
