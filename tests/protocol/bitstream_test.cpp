#include "protocol/bitstream.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

namespace lw::protocol {
namespace {

// One of every stream call, with edge values; serialized by one function like a real message.
struct Everything {
    uint32_t bits1 = 1, bits7 = 0x55, bits32 = 0xdeadbeef, bits31 = 0x7fffffff;
    uint32_t uintRange = 1000;
    uint32_t uintFull = UINT32_MAX;
    uint32_t uintSingle = 42;  // min == max: 0 bits
    int32_t intRange = -17;
    int32_t intFull = std::numeric_limits<int32_t>::min();
    int32_t intMax = std::numeric_limits<int32_t>::max();
    bool flag = true, other = false;
    uint64_t varints[7] = {0, 1, 127, 128, 16383, uint64_t{1} << 63, UINT64_MAX};
    uint64_t raw64 = 0x0123456789abcdefull;
    float floats[6] = {0.0f, -0.0f, 1.5f, std::numeric_limits<float>::infinity(),
                       std::numeric_limits<float>::denorm_min(), -3.25e38f};
    float quantized = 0.3f;
    std::string empty, text = "lightwire", binary = std::string("a\0b\xff", 4), full = std::string(16, 'x');
    uint8_t bytes[5] = {1, 2, 3, 4, 5};

    template <class Stream>
    bool serialize(Stream& s) {
        LW_SERIALIZE_CHECK(s.serializeBits(bits1, 1));
        LW_SERIALIZE_CHECK(s.serializeBits(bits7, 7));
        LW_SERIALIZE_CHECK(s.serializeBits(bits32, 32));
        LW_SERIALIZE_CHECK(s.serializeBits(bits31, 31));
        LW_SERIALIZE_CHECK(s.serializeInt(uintRange, 999u, 1003u));
        LW_SERIALIZE_CHECK(s.serializeInt(uintFull, 0u, UINT32_MAX));
        LW_SERIALIZE_CHECK(s.serializeInt(uintSingle, 42u, 42u));
        LW_SERIALIZE_CHECK(s.serializeInt(intRange, -20, 20));
        LW_SERIALIZE_CHECK(s.serializeInt(intFull, std::numeric_limits<int32_t>::min(), std::numeric_limits<int32_t>::max()));
        LW_SERIALIZE_CHECK(s.serializeInt(intMax, std::numeric_limits<int32_t>::min(), std::numeric_limits<int32_t>::max()));
        LW_SERIALIZE_CHECK(s.serializeBool(flag));
        LW_SERIALIZE_CHECK(s.serializeBool(other));
        for (uint64_t& v : varints) LW_SERIALIZE_CHECK(s.serializeVarint(v));
        LW_SERIALIZE_CHECK(s.serializeUint64(raw64));
        for (float& f : floats) LW_SERIALIZE_CHECK(s.serializeFloat(f));
        LW_SERIALIZE_CHECK(s.serializeQuantized(quantized, -1.0f, 1.0f, 0.01f));
        LW_SERIALIZE_CHECK(s.serializeString(empty, 10));
        LW_SERIALIZE_CHECK(s.serializeString(text, 64));
        LW_SERIALIZE_CHECK(s.serializeString(binary, 4));
        LW_SERIALIZE_CHECK(s.serializeString(full, 16));
        LW_SERIALIZE_CHECK(s.serializeBytes(bytes, sizeof bytes));
        LW_SERIALIZE_CHECK(s.serializeBits(bits1, 1));
        LW_SERIALIZE_CHECK(s.align());
        LW_SERIALIZE_CHECK(s.align());  // aligned already: no-op
        LW_SERIALIZE_CHECK(s.serializeBits(bits7, 7));
        return true;
    }
};

TEST(Bitstream, EveryFunctionRoundTripsAndMeasureMatchesWrite) {
    Everything in;
    std::vector<uint8_t> bytes;
    WriteStream w(bytes);
    ASSERT_TRUE(in.serialize(w));
    MeasureStream m;
    ASSERT_TRUE(in.serialize(m));
    EXPECT_EQ(m.bitsProcessed(), w.bitsProcessed());
    EXPECT_EQ(bytes.size(), w.bytesProcessed());

    Everything out;
    out.bits1 = out.bits7 = out.bits32 = out.bits31 = out.uintRange = out.uintFull = out.uintSingle = 0;
    out.intRange = out.intFull = out.intMax = 0;
    out.flag = false, out.other = true;
    for (auto& v : out.varints) v = 99;
    out.raw64 = 0;
    for (auto& f : out.floats) f = 7.0f;
    out.quantized = 0;
    out.empty = "junk", out.text.clear(), out.binary.clear(), out.full.clear();
    for (auto& b : out.bytes) b = 0;

    ReadStream r(bytes);
    ASSERT_TRUE(out.serialize(r));
    EXPECT_EQ(r.bitsProcessed(), w.bitsProcessed());
    EXPECT_TRUE(r.atEndWithZeroPadding());
    EXPECT_EQ(out.bits1, in.bits1);
    EXPECT_EQ(out.bits7, in.bits7);
    EXPECT_EQ(out.bits32, in.bits32);
    EXPECT_EQ(out.bits31, in.bits31);
    EXPECT_EQ(out.uintRange, in.uintRange);
    EXPECT_EQ(out.uintFull, in.uintFull);
    EXPECT_EQ(out.uintSingle, in.uintSingle);
    EXPECT_EQ(out.intRange, in.intRange);
    EXPECT_EQ(out.intFull, in.intFull);
    EXPECT_EQ(out.intMax, in.intMax);
    EXPECT_EQ(out.flag, in.flag);
    EXPECT_EQ(out.other, in.other);
    for (int i = 0; i < 7; ++i) EXPECT_EQ(out.varints[i], in.varints[i]) << i;
    EXPECT_EQ(out.raw64, in.raw64);
    for (int i = 0; i < 6; ++i) {
        EXPECT_EQ(std::bit_cast<uint32_t>(out.floats[i]), std::bit_cast<uint32_t>(in.floats[i])) << i;
    }
    EXPECT_NEAR(out.quantized, in.quantized, 0.005f);
    EXPECT_EQ(out.empty, in.empty);
    EXPECT_EQ(out.text, in.text);
    EXPECT_EQ(out.binary, in.binary);
    EXPECT_EQ(out.full, in.full);
    for (int i = 0; i < 5; ++i) EXPECT_EQ(out.bytes[i], in.bytes[i]);
}

TEST(Bitstream, LittleEndianBitOrderIsPinned) {
    std::vector<uint8_t> bytes;
    WriteStream w(bytes);
    uint32_t one = 1, three = 3, word = 0x1234, five = 5;
    ASSERT_TRUE(w.serializeBits(one, 1));    // bit 0
    ASSERT_TRUE(w.serializeBits(three, 2));  // bits 1, 2
    ASSERT_TRUE(w.serializeBits(five, 5));   // bits 3..7 = 00101
    ASSERT_TRUE(w.serializeBits(word, 16));
    ASSERT_EQ(bytes.size(), 3u);
    EXPECT_EQ(bytes[0], 0x2f);  // 1 | 3 << 1 | 5 << 3
    EXPECT_EQ(bytes[1], 0x34);
    EXPECT_EQ(bytes[2], 0x12);
}

TEST(Bitstream, PaddingIsZeroAndAppendsAfterExistingBytes) {
    std::vector<uint8_t> bytes = {0xaa, 0xbb};
    WriteStream w(bytes);
    uint32_t v = 1;
    ASSERT_TRUE(w.serializeBits(v, 1));
    ASSERT_TRUE(w.align());
    ASSERT_TRUE(w.serializeBits(v, 3));
    EXPECT_EQ(bytes, (std::vector<uint8_t>{0xaa, 0xbb, 0x01, 0x01}));
    EXPECT_EQ(w.bitsProcessed(), 11u);
}

TEST(Bitstream, RandomSequencesRoundTrip) {
    std::mt19937 rng(1234);
    for (int iter = 0; iter < 2000; ++iter) {
        std::vector<std::pair<uint32_t, int>> fields;
        const int n = 1 + static_cast<int>(rng() % 40);
        for (int i = 0; i < n; ++i) {
            const int bits = 1 + static_cast<int>(rng() % 32);
            const uint32_t value = bits == 32 ? static_cast<uint32_t>(rng()) : static_cast<uint32_t>(rng()) & ((1u << bits) - 1);
            fields.emplace_back(value, bits);
        }
        std::vector<uint8_t> bytes;
        WriteStream w(bytes);
        for (auto [value, bits] : fields) ASSERT_TRUE(w.serializeBits(value, bits));
        ReadStream r(bytes);
        for (auto [value, bits] : fields) {
            uint32_t got = 0;
            ASSERT_TRUE(r.serializeBits(got, bits));
            ASSERT_EQ(got, value);
        }
        EXPECT_TRUE(r.atEndWithZeroPadding());
    }
}

TEST(Bitstream, WriterRejectsValuesItsFieldCannotHold) {
    std::vector<uint8_t> bytes;
    {
        WriteStream w(bytes);
        uint32_t v = 8;
        EXPECT_FALSE(w.serializeBits(v, 3));
        EXPECT_TRUE(w.error());
        uint32_t ok = 1;
        EXPECT_FALSE(w.serializeBits(ok, 1)) << "errors are sticky";
    }
    {
        WriteStream w(bytes);
        uint32_t v = 11;
        EXPECT_FALSE(w.serializeInt(v, 0u, 10u));
    }
    {
        WriteStream w(bytes);
        int32_t v = -11;
        EXPECT_FALSE(w.serializeInt(v, -10, 10));
    }
    {
        WriteStream w(bytes);
        std::string s(11, 'a');
        EXPECT_FALSE(w.serializeString(s, 10));
    }
    {
        WriteStream w(bytes);
        uint32_t v = 0;
        EXPECT_FALSE(w.serializeBits(v, 0));
        WriteStream w2(bytes);
        EXPECT_FALSE(w2.serializeBits(v, 33));
    }
    {
        WriteStream w(bytes);
        float f = 0;
        EXPECT_FALSE(w.serializeQuantized(f, 1.0f, 0.0f, 0.1f));
        WriteStream w2(bytes);
        EXPECT_FALSE(w2.serializeQuantized(f, 0.0f, 1.0f, 0.0f));
    }
    MeasureStream m;
    std::string s(11, 'a');
    EXPECT_FALSE(m.serializeString(s, 10));
}

TEST(Bitstream, ReaderNeverReadsPastTheEnd) {
    const std::vector<uint8_t> bytes = {0xff};
    ReadStream r(bytes);
    uint32_t v = 0;
    EXPECT_FALSE(r.serializeBits(v, 9));
    EXPECT_TRUE(r.error());
    EXPECT_FALSE(r.serializeBits(v, 1)) << "errors are sticky";

    ReadStream empty(std::span<const uint8_t>{});
    bool b = false;
    EXPECT_FALSE(empty.serializeBool(b));
    uint64_t u = 0;
    ReadStream r2(bytes);
    EXPECT_FALSE(r2.serializeUint64(u));
    ReadStream r3(bytes);
    float f = 0;
    EXPECT_FALSE(r3.serializeFloat(f));
    ReadStream r4(bytes);
    uint8_t out[2];
    EXPECT_FALSE(r4.serializeBytes(out, 2));
}

TEST(Bitstream, ReaderRejectsOutOfRangeIntegers) {
    std::vector<uint8_t> bytes;
    WriteStream w(bytes);
    uint32_t seven = 7;
    ASSERT_TRUE(w.serializeBits(seven, 3));
    {
        ReadStream r(bytes);
        uint32_t v = 0;
        EXPECT_FALSE(r.serializeInt(v, 0u, 5u));  // 3 bits, 7 > 5
    }
    {
        ReadStream r(bytes);
        int32_t v = 0;
        EXPECT_FALSE(r.serializeInt(v, -3, 2));  // span 5, raw 7
    }
    {
        ReadStream r(bytes);
        int32_t v = 0;
        EXPECT_TRUE(r.serializeInt(v, -3, 4));
        EXPECT_EQ(v, 4);
    }
    {
        // Quantized: 0.1 resolution over [0, 0.5] is 5 steps in 3 bits; code 7 is out of range.
        ReadStream r(bytes);
        float f = 0;
        EXPECT_FALSE(r.serializeQuantized(f, 0.0f, 0.5f, 0.1f));
    }
}

TEST(Bitstream, VarintReaderRejectsOverlongAndNonMinimal) {
    auto readVarint = [](std::vector<uint8_t> bytes, uint64_t& v) {
        ReadStream r(bytes);
        return r.serializeVarint(v);
    };
    uint64_t v = 0;
    EXPECT_TRUE(readVarint({0x80 | 0x2c, 0x02}, v));
    EXPECT_EQ(v, 300u);
    EXPECT_FALSE(readVarint({0x80, 0x00}, v)) << "non-minimal";
    EXPECT_FALSE(readVarint({0x80, 0x80}, v)) << "truncated";
    std::vector<uint8_t> max(9, 0xff);
    max.push_back(0x01);
    EXPECT_TRUE(readVarint(max, v));
    EXPECT_EQ(v, UINT64_MAX);
    std::vector<uint8_t> overflow(9, 0xff);
    overflow.push_back(0x02);
    EXPECT_FALSE(readVarint(overflow, v)) << "65 bits";
    std::vector<uint8_t> eleven(10, 0xff);
    eleven.push_back(0x01);
    EXPECT_FALSE(readVarint(eleven, v)) << "11 groups";

    for (uint64_t value : {uint64_t{0}, uint64_t{127}, uint64_t{128}, uint64_t{1} << 35, UINT64_MAX}) {
        std::vector<uint8_t> bytes;
        WriteStream w(bytes);
        ASSERT_TRUE(w.serializeVarint(value));
        EXPECT_EQ(static_cast<int>(w.bitsProcessed()), varintBits(value));
    }
}

TEST(Bitstream, StringReaderChecksLengthBeforeAllocating) {
    // Length 255 of max 1000 (10 bits), then only 3 bytes of text.
    std::vector<uint8_t> bytes;
    WriteStream w(bytes);
    uint32_t length = 255;
    ASSERT_TRUE(w.serializeInt(length, 0u, 1000u));
    ASSERT_TRUE(w.align());
    uint8_t text[3] = {'a', 'b', 'c'};
    ASSERT_TRUE(w.serializeBytes(text, 3));
    ReadStream r(bytes);
    std::string s;
    EXPECT_FALSE(r.serializeString(s, 1000));
    EXPECT_TRUE(s.empty());

    ReadStream tooLong(bytes);
    EXPECT_FALSE(tooLong.serializeString(s, 100)) << "255 > maxLength 100 (7 bits read as 127)";
}

TEST(Bitstream, ReaderRejectsNonZeroPaddingAndTrailingBytes) {
    const std::vector<uint8_t> bytes = {0x03};  // bit 0 = value, bit 1 = padding set
    {
        ReadStream r(bytes);
        uint32_t v = 0;
        ASSERT_TRUE(r.serializeBits(v, 1));
        EXPECT_FALSE(r.align());
    }
    {
        ReadStream r(bytes);
        uint32_t v = 0;
        ASSERT_TRUE(r.serializeBits(v, 1));
        EXPECT_FALSE(r.atEndWithZeroPadding());
    }
    const std::vector<uint8_t> twoBytes = {0x01, 0x00};
    ReadStream r(twoBytes);
    uint32_t v = 0;
    ASSERT_TRUE(r.serializeBits(v, 1));
    EXPECT_FALSE(r.atEndWithZeroPadding()) << "a whole extra byte is trailing garbage";
}

TEST(Bitstream, QuantizedBoundsAndClamping) {
    const QuantizedRange r = quantizedRange(-1.0f, 1.0f, 1.0f / 4096.0f);
    EXPECT_TRUE(r.valid);
    EXPECT_EQ(r.steps, 8192u);
    EXPECT_EQ(r.bits, 14);
    std::mt19937 rng(7);
    std::uniform_real_distribution<float> dist(-1.0f, 1.0f);
    for (int i = 0; i < 10000; ++i) {
        float v = dist(rng);
        std::vector<uint8_t> bytes;
        WriteStream w(bytes);
        ASSERT_TRUE(w.serializeQuantized(v, -1.0f, 1.0f, 1.0f / 4096.0f));
        ReadStream rs(bytes);
        float got = 0;
        ASSERT_TRUE(rs.serializeQuantized(got, -1.0f, 1.0f, 1.0f / 4096.0f));
        ASSERT_LE(std::abs(got - v), 0.5f / 4096.0f + 1e-7f);
    }
    const float nan = std::numeric_limits<float>::quiet_NaN(), inf = std::numeric_limits<float>::infinity();
    EXPECT_EQ(codeToQuantized(quantizeToCode(nan, -1, 1, 8192), -1, 1, 8192), -1.0f);
    EXPECT_EQ(codeToQuantized(quantizeToCode(inf, -1, 1, 8192), -1, 1, 8192), 1.0f);
    EXPECT_EQ(codeToQuantized(quantizeToCode(-inf, -1, 1, 8192), -1, 1, 8192), -1.0f);
    EXPECT_EQ(codeToQuantized(quantizeToCode(0.0f, -1, 1, 8192), -1, 1, 8192), 0.0f);
    EXPECT_EQ(quantizedRange(2.0f, 2.0f, 0.1f).bits, 0);
    EXPECT_TRUE(quantizedRange(2.0f, 2.0f, 0.1f).valid);
    EXPECT_FALSE(quantizedRange(nan, 1.0f, 0.1f).valid);
    EXPECT_FALSE(quantizedRange(0.0f, 1e30f, 1e-30f).valid) << "more than 2^31 steps";
}

}  // namespace
}  // namespace lw::protocol
