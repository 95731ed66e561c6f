#include "protocol/frame.h"

#include <gtest/gtest.h>

namespace lw::protocol {
namespace {

std::vector<uint8_t> header(uint32_t length, uint8_t type) {
    return {static_cast<uint8_t>(length), static_cast<uint8_t>(length >> 8), static_cast<uint8_t>(length >> 16),
            static_cast<uint8_t>(length >> 24), type};
}

TEST(Frame, HeaderLayout) {
    const std::vector<uint8_t> frame = encodeFrame(Ack{300});
    // Ack{300} payload: varint 300 = 0xac 0x02.
    EXPECT_EQ(frame, (std::vector<uint8_t>{2, 0, 0, 0, static_cast<uint8_t>(MessageType::Ack), 0xac, 0x02}));
}

TEST(Frame, ByteByByteFeedYieldsEveryFrame) {
    std::vector<uint8_t> stream;
    ASSERT_TRUE(appendFrame(stream, Hello{}));
    ASSERT_TRUE(appendFrame(stream, Ack{7}));
    ASSERT_TRUE(appendFrame(stream, KeepAlive{123456789}));
    ASSERT_TRUE(appendFrame(stream, ErrorMessage{ErrorCode::SlowClient, "too slow"}));
    FrameReader reader;
    std::vector<Frame> frames;
    for (uint8_t byte : stream) {
        reader.feed(std::span(&byte, 1));
        Frame f;
        while (reader.next(f) == FrameReader::Status::Frame) frames.push_back(std::move(f));
    }
    ASSERT_EQ(frames.size(), 4u);
    Hello hello;
    EXPECT_TRUE(decode(frames[0], hello));
    EXPECT_EQ(hello, Hello{});
    Ack ack;
    EXPECT_TRUE(decode(frames[1], ack));
    EXPECT_EQ(ack.version, 7u);
    KeepAlive keepAlive;
    EXPECT_TRUE(decode(frames[2], keepAlive));
    EXPECT_EQ(keepAlive.serverTimeMicros, 123456789u);
    ErrorMessage error;
    EXPECT_TRUE(decode(frames[3], error));
    EXPECT_EQ(error.code, ErrorCode::SlowClient);
    EXPECT_EQ(error.text, "too slow");
    EXPECT_FALSE(decode(frames[1], hello)) << "type must match";
    Frame f;
    EXPECT_EQ(reader.next(f), FrameReader::Status::NeedMore);
    EXPECT_EQ(reader.partialBytes(), 0u);
}

TEST(Frame, WholeStreamInOneFeedAndRandomSplits) {
    std::vector<uint8_t> stream;
    for (uint64_t v = 1; v <= 50; ++v) ASSERT_TRUE(appendFrame(stream, Ack{v * 1000}));
    for (size_t chunk : {size_t{1}, size_t{3}, size_t{7}, size_t{64}, stream.size()}) {
        FrameReader reader;
        uint64_t expected = 1;
        for (size_t at = 0; at < stream.size(); at += chunk) {
            reader.feed(std::span(stream).subspan(at, std::min(chunk, stream.size() - at)));
            Frame f;
            while (reader.next(f) == FrameReader::Status::Frame) {
                Ack ack;
                ASSERT_TRUE(decode(f, ack));
                EXPECT_EQ(ack.version, expected++ * 1000);
            }
        }
        EXPECT_EQ(expected, 51u) << "chunk " << chunk;
    }
}

TEST(Frame, OversizedLengthRejectedFromTheHeaderAlone) {
    FrameReader reader;
    const std::vector<uint8_t> h = header(kMaxFrameBytes + 1, static_cast<uint8_t>(MessageType::LightUpdate));
    reader.feed(h);
    Frame f;
    EXPECT_EQ(reader.next(f), FrameReader::Status::Error);
    EXPECT_EQ(reader.error(), ErrorCode::FrameTooLarge);
    EXPECT_NE(reader.errorText().find("4194305"), std::string::npos) << reader.errorText();
    EXPECT_EQ(reader.partialCapacity(), 0u) << "nothing buffered";
    const std::vector<uint8_t> more(1000, 0);
    reader.feed(more);
    EXPECT_EQ(reader.partialBytes(), 0u) << "input after an error is ignored";
    EXPECT_EQ(reader.next(f), FrameReader::Status::Error);

    FrameReader huge;
    huge.feed(header(UINT32_MAX, 1));
    EXPECT_EQ(huge.next(f), FrameReader::Status::Error);
    EXPECT_EQ(huge.error(), ErrorCode::FrameTooLarge);
}

TEST(Frame, MaximumLengthAcceptedAndBufferGrowsOnlyWithData) {
    FrameReader reader;
    reader.feed(header(kMaxFrameBytes, static_cast<uint8_t>(MessageType::LightUpdate)));
    const std::vector<uint8_t> some(10, 0);
    reader.feed(some);
    Frame f;
    EXPECT_EQ(reader.next(f), FrameReader::Status::NeedMore);
    EXPECT_LE(reader.partialCapacity(), 4096u) << "a 4 MiB announcement does not allocate 4 MiB";
    const std::vector<uint8_t> rest(kMaxFrameBytes - 10, 0);
    reader.feed(rest);
    ASSERT_EQ(reader.next(f), FrameReader::Status::Frame);
    EXPECT_EQ(f.payload.size(), kMaxFrameBytes);
    EXPECT_LE(f.payload.capacity(), kMaxFrameBytes) << "never grows past the announced length";
}

// 8 and 9 are the compact update layouts (kCapabilityFieldDeltas); 10 is the first unknown type.
TEST(Frame, UnknownTypeAndCompressionFlagRejected) {
    for (uint8_t type : {uint8_t{0}, uint8_t{10}, uint8_t{0x7f}}) {
        FrameReader reader;
        reader.feed(header(0, type));
        Frame f;
        EXPECT_EQ(reader.next(f), FrameReader::Status::Error) << int(type);
        EXPECT_EQ(reader.error(), ErrorCode::MalformedFrame);
        EXPECT_NE(reader.errorText().find("unknown message type"), std::string::npos);
    }
    FrameReader reader;
    reader.feed(header(2, kFrameFlagZstd | static_cast<uint8_t>(MessageType::LightUpdate)));
    Frame f;
    EXPECT_EQ(reader.next(f), FrameReader::Status::Error);
    EXPECT_NE(reader.errorText().find("zstd"), std::string::npos);
}

TEST(Frame, FramesBeforeAnErrorAreStillDelivered) {
    std::vector<uint8_t> stream = encodeFrame(Ack{1});
    const std::vector<uint8_t> bad = header(0, 99);
    stream.insert(stream.end(), bad.begin(), bad.end());
    FrameReader reader;
    reader.feed(stream);
    Frame f;
    EXPECT_EQ(reader.next(f), FrameReader::Status::Frame);
    EXPECT_EQ(reader.next(f), FrameReader::Status::Error);
}

TEST(Frame, TruncatedAndPaddedPayloadsFailToDecode) {
    Hello hello;
    hello.clientName = "viewer";
    const std::vector<uint8_t> frame = encodeFrame(hello);
    Frame f{MessageType::Hello, std::vector<uint8_t>(frame.begin() + kFrameHeaderBytes, frame.end())};
    Hello out;
    ASSERT_TRUE(decode(f, out));
    for (size_t cut = 0; cut < f.payload.size(); ++cut) {
        Frame truncated{MessageType::Hello, std::vector<uint8_t>(f.payload.begin(), f.payload.begin() + cut)};
        EXPECT_FALSE(decode(truncated, out)) << cut;
    }
    Frame longer = f;
    longer.payload.push_back(0);
    EXPECT_FALSE(decode(longer, out)) << "trailing zero byte";
    Frame junk = f;
    junk.payload.push_back(0x5a);
    EXPECT_FALSE(decode(junk, out)) << "trailing garbage";
    EXPECT_EQ(out.clientName, "viewer") << "failed decodes leave the output untouched";

    // A truncated frame never completes in the reader.
    FrameReader reader;
    reader.feed(std::span(frame).first(frame.size() - 1));
    Frame g;
    EXPECT_EQ(reader.next(g), FrameReader::Status::NeedMore);
}

TEST(Frame, NonZeroPaddingBitsRejected) {
    // Two removals with dense ids are 49 bits: 7 padding bits in the last byte, which must be zero.
    LightUpdate update{0, 1, {LightDelta{0, FieldRemoved, {}}, LightDelta{1, FieldRemoved, lw::Light{.id = 1}}}};
    std::vector<uint8_t> frame = encodeFrame(update);
    ASSERT_FALSE(frame.empty());
    std::vector<uint8_t> payload(frame.begin() + kFrameHeaderBytes, frame.end());
    LightUpdate out;
    ASSERT_TRUE(decodePayload(payload, out));
    ASSERT_NE(measureBits(update, {}) % 8, 0u);
    payload.back() |= 0x80;
    EXPECT_FALSE(decodePayload(payload, out));
}

}  // namespace
}  // namespace lw::protocol
