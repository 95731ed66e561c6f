// Bytes from the network may be hostile (DESIGN.md, "Protocol"): random and mutated bytes go into every
// decoder and the frame reader. Nothing may crash, throw or allocate much more than the input.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "protocol/frame.h"
#include "tests/protocol/test_util.h"

namespace lw::protocol {
namespace {

const QuantizationContext kCtx{Bounds{glm::vec3(-20.0f), glm::vec3(20.0f)}};

std::vector<uint8_t> randomBytes(std::mt19937& rng, size_t maxSize) {
    std::vector<uint8_t> bytes(rng() % (maxSize + 1));
    for (uint8_t& b : bytes) b = static_cast<uint8_t>(rng());
    return bytes;
}

// Decodes and, on success, checks the decoded message is sane and writes again.
template <class M>
int tryDecode(std::span<const uint8_t> payload) {
    M message;
    if (!decodePayload(payload, message, kCtx)) return 0;
    EXPECT_FALSE(encodeFrame(message, kCtx).empty());
    return 1;
}

template <>
int tryDecode<LightUpdate>(std::span<const uint8_t> payload) {
    LightUpdate message;
    if (!decodePayload(payload, message, kCtx)) return 0;
    // Every delta costs at least 9 bits, so a payload of n bytes holds at most 8n/9 deltas.
    EXPECT_LE(message.deltas.size(), payload.size() * 8 / 9 + 1);
    for (const LightDelta& d : message.deltas) {
        const lw::Light& l = d.value;
        EXPECT_TRUE(std::isfinite(l.position.x) && std::isfinite(l.intensity.r) && std::isfinite(l.rangeMeters) &&
                    std::isfinite(l.direction.z) && std::isfinite(l.cosInner));
        EXPECT_LE(static_cast<int>(l.type), 3);
    }
    EXPECT_FALSE(encodeFrame(message, kCtx).empty());
    return 1;
}

int decodeAll(std::span<const uint8_t> payload) {
    return tryDecode<Hello>(payload) + tryDecode<Welcome>(payload) + tryDecode<ErrorMessage>(payload) +
           tryDecode<Ack>(payload) + tryDecode<KeepAlive>(payload) + tryDecode<LightUpdate>(payload);
}

TEST(HostileInput, RandomBytesIntoEveryDecoder) {
    std::mt19937 rng(0xC0FFEE);
    int decoded = 0;
    for (int i = 0; i < 100000; ++i) {
        const std::vector<uint8_t> bytes = randomBytes(rng, i % 10 == 0 ? 600 : 40);
        decoded += decodeAll(bytes);
        (void)checkHelloPreamble(bytes);
    }
    std::printf("random payloads that happened to decode: %d of 600000 attempts\n", decoded);
}

TEST(HostileInput, MutatedValidMessagesIntoEveryDecoder) {
    std::mt19937 rng(0xBADF00D);
    std::vector<std::vector<uint8_t>> seeds;
    auto payloadOf = [](const std::vector<uint8_t>& frame) {
        return std::vector<uint8_t>(frame.begin() + kFrameHeaderBytes, frame.end());
    };
    Hello hello;
    hello.authToken = "token";
    hello.clientName = "client";
    seeds.push_back(payloadOf(encodeFrame(hello)));
    Welcome welcome;
    welcome.sceneBounds = kCtx.sceneBounds;
    welcome.serverName = "server";
    seeds.push_back(payloadOf(encodeFrame(welcome)));
    seeds.push_back(payloadOf(encodeFrame(ErrorMessage{ErrorCode::Internal, "oops"})));
    seeds.push_back(payloadOf(encodeFrame(Ack{123456})));
    seeds.push_back(payloadOf(encodeFrame(KeepAlive{99})));
    for (int i = 0; i < 8; ++i) seeds.push_back(payloadOf(encodeFrame(test::randomUpdate(rng, kCtx.sceneBounds, 1 + rng() % 30), kCtx)));

    int decoded = 0;
    for (int i = 0; i < 100000; ++i) {
        std::vector<uint8_t> bytes = seeds[rng() % seeds.size()];
        const int mutations = 1 + static_cast<int>(rng() % 4);
        for (int m = 0; m < mutations && !bytes.empty(); ++m) {
            switch (rng() % 4) {
                case 0: bytes[rng() % bytes.size()] ^= static_cast<uint8_t>(1u << (rng() % 8)); break;
                case 1: bytes[rng() % bytes.size()] = static_cast<uint8_t>(rng()); break;
                case 2: bytes.resize(rng() % bytes.size()); break;
                case 3: bytes.insert(bytes.begin() + static_cast<std::ptrdiff_t>(rng() % bytes.size()), static_cast<uint8_t>(rng())); break;
            }
        }
        decoded += decodeAll(bytes);
    }
    std::printf("mutated payloads that still decoded: %d\n", decoded);
}

TEST(HostileInput, HugeCountsAndLengthsAreRejectedBeforeAllocating) {
    // LightUpdate claiming 2^20 deltas (the cap) in a 20-byte payload.
    std::vector<uint8_t> bytes;
    WriteStream w(bytes);
    uint64_t base = 0, version = 1, count = kMaxDeltasPerUpdate;
    ASSERT_TRUE(w.serializeVarint(base) && w.serializeVarint(version) && w.serializeVarint(count));
    bytes.resize(20, 0);
    LightUpdate update;
    EXPECT_FALSE(decodePayload(bytes, update, kCtx));
    EXPECT_EQ(update.deltas.capacity(), 0u);

    // Over the cap, with the bytes to back it: rejected by the cap.
    std::vector<uint8_t> big;
    WriteStream w2(big);
    uint64_t over = kMaxDeltasPerUpdate + 1;
    ASSERT_TRUE(w2.serializeVarint(base) && w2.serializeVarint(version) && w2.serializeVarint(over));
    big.resize(big.size() + (kMaxDeltasPerUpdate + 1) * 2, 0);
    EXPECT_FALSE(decodePayload(big, update, kCtx));

    // Hello whose auth token length says 256 but 3 bytes follow.
    std::vector<uint8_t> hello;
    WriteStream w3(hello);
    uint32_t magic = kMagic, ver = kProtocolVersion, caps = 0, len = 256;
    uint64_t zero = 0;
    ASSERT_TRUE(w3.serializeBits(magic, 32) && w3.serializeBits(ver, 16) && w3.serializeVarint(zero) &&
                w3.serializeVarint(zero) && w3.serializeBits(caps, 32) && w3.serializeInt(len, 0u, kMaxAuthTokenLength));
    hello.insert(hello.end(), {'a', 'b', 'c'});
    Hello h;
    EXPECT_FALSE(decodePayload(hello, h, kCtx));
}

// An id gap is a varint of up to 64 bits; previous + 2 + gap must not wrap back to the previous id or
// below it (the fuzzer found an update part whose 33 deltas held id 92 twice, which decoded and then
// could not be encoded again). Both layouts.
// Two deltas with empty masks, ids 92 and 92 + 2 + gap, the second not dense and its gap a varint (in
// the compact layout: a new shape, then the gap's varint class and a repeat of the shape).
std::vector<uint8_t> updateWithIdGap(bool compact, uint64_t gap) {
    std::vector<uint8_t> bytes;
    WriteStream w(bytes);
    uint64_t base = 0, version = 1, count = 2, firstId = 92;
    uint32_t zeroMask = 0, gapClassVarint = 3;
    bool no = false, yes = true;
    bool ok = w.serializeVarint(base) && w.serializeVarint(version) && w.serializeVarint(count) && w.serializeVarint(firstId);
    if (compact) ok = ok && w.serializeBool(no) && w.serializeBool(no);  // not a known shape, not the short form
    ok = ok && w.serializeBits(zeroMask, 8) && w.serializeBool(no);      // delta 1: not dense
    if (compact) ok = ok && w.serializeBits(gapClassVarint, 2);
    ok = ok && w.serializeVarint(gap);
    ok = ok && (compact ? w.serializeBool(yes) && w.serializeBool(no) : w.serializeBits(zeroMask, 8));
    EXPECT_TRUE(ok);
    return bytes;
}

// An id gap is a varint of up to 64 bits; previous + 2 + gap must not wrap back to the previous id or
// below it (the fuzzer found an update part whose 33 deltas held id 92 twice, which decoded and then
// could not be encoded again). Both layouts.
TEST(HostileInput, IdGapsThatWrapAroundAreRejected) {
    for (bool compact : {false, true}) {
        for (uint64_t gap : {UINT64_MAX - 1, UINT64_MAX, uint64_t{UINT32_MAX} + 1, uint64_t{1} << 63}) {
            LightUpdate update;
            EXPECT_FALSE(decodePayload(updateWithIdGap(compact, gap), compact, update, kCtx)) << (compact ? "compact" : "full") << ", gap " << gap;
        }
        // The same bytes with a gap that fits decode.
        LightUpdate update;
        ASSERT_TRUE(decodePayload(updateWithIdGap(compact, 5000), compact, update, kCtx)) << (compact ? "compact" : "full");
        ASSERT_EQ(update.deltas.size(), 2u);
        EXPECT_EQ(update.deltas[1].id, 92u + 2u + 5000u);
        EXPECT_FALSE(encodeFrame(update, kCtx).empty());
    }
}

TEST(HostileInput, RandomStreamsIntoTheFrameReader) {
    std::mt19937 rng(31337);
    size_t frames = 0;
    for (int i = 0; i < 100000; ++i) {
        std::vector<uint8_t> bytes = randomBytes(rng, 64);
        // Make some headers plausible so bodies get buffered and decoded.
        if (bytes.size() >= 5 && rng() % 2) {
            bytes[1] = bytes[2] = bytes[3] = 0;
            bytes[0] %= 60;
            bytes[4] = static_cast<uint8_t>(1 + rng() % 6);
        }
        FrameReader reader;
        size_t at = 0;
        while (at < bytes.size()) {
            const size_t n = std::min<size_t>(1 + rng() % 16, bytes.size() - at);
            reader.feed(std::span(bytes).subspan(at, n));
            at += n;
            ASSERT_LE(reader.partialCapacity(), size_t{kMaxFrameBytes});
            ASSERT_LE(reader.partialBytes(), kFrameHeaderBytes + kMaxFrameBytes);
            Frame f;
            FrameReader::Status s;
            while ((s = reader.next(f)) == FrameReader::Status::Frame) {
                ++frames;
                decodeAll(f.payload);
            }
            if (s == FrameReader::Status::Error) {
                ASSERT_NE(reader.error(), ErrorCode::None);
                ASSERT_FALSE(reader.errorText().empty());
                break;
            }
        }
    }
    std::printf("frames extracted from random streams: %zu\n", frames);
}

}  // namespace
}  // namespace lw::protocol
