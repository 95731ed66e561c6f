// The protocol's additive extensions (kCapabilityPositionDelta, kCapabilityMultipart,
// kCapabilityZstd): golden bytes that pin them, round-trip properties, and the shared LightState
// paths that produce them (position deltas, budget subsets).
#include <random>

#include <gtest/gtest.h>

#include "client/net/light_table.h"
#include "protocol/frame.h"
#include "server/light_state.h"
#include "tests/net/net_test_util.h"

namespace lw {
namespace {

using namespace protocol;
const QuantizationContext kCtx{test::kTestBounds};

std::vector<uint8_t> hex(std::initializer_list<int> v) { return std::vector<uint8_t>(v.begin(), v.end()); }

TEST(ProtocolExt, GoldenPositionDelta) {
    LightUpdate u;
    u.baseVersion = 4;
    u.version = 5;
    LightDelta d;
    d.id = 7;
    d.mask = FieldPositionDelta;
    d.value.id = 7;
    d.positionDelta = {1, -3, 300};  // zigzag 2, 5, 600: classes 0, 0, 2
    u.deltas = {d};
    const auto bytes = encodeFrame(u, kCtx);
    // header (len 7, type 3) | base 4 | version 5 | count 1 | id 7 | mask 0x40 | then bit-packed:
    // axis x: class 00, 0010; y: class 00, 0101; z: class 10, 0010 0101 1000 (600, 12 bits).
    // Stream bits, least significant first: 00 0100 | 00 1010 | 01 000110100100 -> 08 25 96 00.
    EXPECT_EQ(bytes, hex({0x09, 0x00, 0x00, 0x00, 0x03, 0x04, 0x05, 0x01, 0x07, 0x40, 0x08, 0x25, 0x96, 0x00})) << ::testing::PrintToString(bytes);
    LightUpdate back;
    ASSERT_TRUE(decodePayload(std::span(bytes).subspan(kFrameHeaderBytes), back, kCtx));
    EXPECT_EQ(back.deltas[0].positionDelta, d.positionDelta);
}

TEST(ProtocolExt, GoldenLightUpdatePart) {
    LightUpdatePart p;
    p.part = 1;
    p.partCount = 3;
    p.update.baseVersion = 0;
    p.update.version = 9;
    p.update.deltas = {LightDelta{2, FieldRemoved, Light{.id = 2}}};
    const auto bytes = encodeFrame(p, kCtx);
    EXPECT_EQ(bytes, hex({0x07, 0x00, 0x00, 0x00, 0x07, 0x01, 0x03, 0x00, 0x09, 0x01, 0x02, 0x80})) << ::testing::PrintToString(bytes);
    LightUpdatePart back;
    ASSERT_TRUE(decodePayload(std::span(bytes).subspan(kFrameHeaderBytes), back, kCtx));
    EXPECT_EQ(back.part, 1u);
    EXPECT_EQ(back.partCount, 3u);
    EXPECT_EQ(back.update.version, 9u);
}

TEST(ProtocolExt, HostilePartsAndDeltasAreRejected) {
    auto payloadOf = [](std::vector<uint8_t> frame) { return std::vector<uint8_t>(frame.begin() + kFrameHeaderBytes, frame.end()); };
    LightUpdatePart p;
    p.update.version = 1;
    std::vector<uint8_t> bytes = payloadOf(encodeFrame(p, kCtx));
    ASSERT_FALSE(bytes.empty());
    LightUpdatePart out;
    bytes[0] = 5;  // part 5 of 1
    EXPECT_FALSE(decodePayload(bytes, out, kCtx));
    bytes[0] = 0;
    bytes[1] = 0;  // 0 parts
    EXPECT_FALSE(decodePayload(bytes, out, kCtx));
    // A non-shortest class for a position delta: value 2 written in class 1 (8 bits).
    LightUpdate u;
    u.version = 1;
    LightDelta d;
    d.id = 0;
    d.mask = FieldPositionDelta;
    u.deltas = {d};
    std::vector<uint8_t> ok = payloadOf(encodeFrame(u, kCtx));
    LightUpdate decoded;
    ASSERT_TRUE(decodePayload(ok, decoded, kCtx));
    std::vector<uint8_t> bad = ok;
    bad[bad.size() - 3] |= 0x01;  // x axis class 00 -> 01: reads 8 bits of a value that fits 4
    EXPECT_FALSE(decodePayload(bad, decoded, kCtx));
}

TEST(ProtocolExt, PositionDeltaRoundTripIsExactForEveryCodePair) {
    std::mt19937 rng(7);
    std::uniform_int_distribution<int> code(0, 65535), small(-40, 40);
    for (int i = 0; i < 200000; ++i) {
        const PositionCode from{static_cast<uint16_t>(code(rng)), static_cast<uint16_t>(code(rng)), static_cast<uint16_t>(code(rng))};
        PositionCode to = from;
        if (i % 2) {
            to = {static_cast<uint16_t>(code(rng)), static_cast<uint16_t>(code(rng)), static_cast<uint16_t>(code(rng))};
        } else {
            to.x = static_cast<uint16_t>(to.x + small(rng));
            to.y = static_cast<uint16_t>(to.y + small(rng));
        }
        const auto d = positionCodeDelta(from, to);
        ASSERT_EQ(applyPositionCodeDelta(from, d), to);
        // Over the wire, from the position the receiver decoded.
        LightUpdate u;
        u.baseVersion = 1;
        u.version = 2;
        LightDelta ld;
        ld.id = 3;
        ld.mask = FieldPositionDelta;
        ld.value.id = 3;
        ld.positionDelta = d;
        u.deltas = {ld};
        if (i % 1000 == 0 || i < 2000) {
            const auto bytes = encodeFrame(u, kCtx);
            LightUpdate back;
            ASSERT_TRUE(decodePayload(std::span(bytes).subspan(kFrameHeaderBytes), back, kCtx));
            Light old;
            old.position = decodePosition(from, kCtx.sceneBounds);
            ASSERT_EQ(encodePosition(old.position, kCtx.sceneBounds), from) << "decode -> encode is exact in these bounds";
            const Light moved = applyDelta(old, back.deltas[0], kCtx);
            ASSERT_EQ(encodePosition(moved.position, kCtx.sceneBounds), to);
        }
    }
}

TEST(ProtocolExt, ZstdFramesOnlyWhereTheyPayAndOnlyWhenNegotiated) {
    LightUpdate big;
    big.version = 1;
    for (uint32_t i = 0; i < 2000; ++i) big.deltas.push_back(LightDelta{i, kAllFields, test::gridVpl(i)});
    std::vector<uint8_t> frame = encodeFrame(big, kCtx);
    const size_t raw = frame.size();
    ASSERT_TRUE(compressFrame(frame));
    EXPECT_LT(frame.size(), raw);
    EXPECT_TRUE(frame[4] & kFrameFlagZstd);
    std::printf("zstd: a 2000-light snapshot %zu -> %zu bytes\n", raw, frame.size());

    std::vector<uint8_t> small = encodeFrame(Ack{3});
    EXPECT_FALSE(compressFrame(small)) << "below the threshold";

    FrameReader plain;
    plain.feed(frame);
    Frame f;
    EXPECT_EQ(plain.next(f), FrameReader::Status::Error);
    FrameReader negotiated(FrameReaderLimits{kMaxFrameBytes, true});
    negotiated.feed(frame);
    ASSERT_EQ(negotiated.next(f), FrameReader::Status::Frame);
    LightUpdate back;
    ASSERT_TRUE(decode(f, back, kCtx));
    EXPECT_EQ(back.deltas.size(), big.deltas.size());

    // A zstd frame that claims to decompress past the limit is refused before allocating.
    FrameReader strict(FrameReaderLimits{1000, true});
    strict.feed(frame);
    EXPECT_EQ(strict.next(f), FrameReader::Status::Error);
    EXPECT_EQ(strict.error(), ErrorCode::FrameTooLarge);
    // Garbage with the flag set.
    std::vector<uint8_t> junk = {8, 0, 0, 0, static_cast<uint8_t>(kFrameFlagZstd | 3), 1, 2, 3, 4, 5, 6, 7, 8};
    FrameReader r2(FrameReaderLimits{kMaxFrameBytes, true});
    r2.feed(junk);
    EXPECT_EQ(r2.next(f), FrameReader::Status::Error);
}

TEST(ProtocolExt, SplitUpdatePartsCoverTheUpdateInOrder) {
    LightUpdate u;
    u.version = 3;
    for (uint32_t i = 0; i < 1000; i += 3) u.deltas.push_back(LightDelta{i, kAllFields, test::gridVpl(i)});
    const auto parts = splitUpdate(u, 100);
    ASSERT_EQ(parts.size(), 4u);
    LightTable table;
    LightUpdate joined;
    for (const auto& p : parts) {
        EXPECT_EQ(p.partCount, 4u);
        EXPECT_FALSE(encodeFrame(p, kCtx).empty());
        joined.deltas.insert(joined.deltas.end(), p.update.deltas.begin(), p.update.deltas.end());
    }
    ASSERT_EQ(joined.deltas.size(), u.deltas.size());
    for (size_t i = 0; i < u.deltas.size(); ++i) EXPECT_EQ(joined.deltas[i].id, u.deltas[i].id);
    EXPECT_GT(safeDeltasPerPart(), 150000u) << "a 4 MiB frame holds ~160k worst-case (205-bit) deltas";
}

TEST(ProtocolExt, LightStateSendsShortPositionDeltasToClientsOneMoveBehind) {
    LightState state(kCtx);
    LightTable table;
    std::string why;
    state.replace(test::gridVpls(500, 0.0f));
    ASSERT_TRUE(table.apply(state.changesSince(0, true), kCtx, why)) << why;
    for (int step = 1; step <= 20; ++step) {
        state.replace(test::gridVpls(500, 0.1f * static_cast<float>(step)));
        const LightUpdate u = state.changesSince(table.version(), true);
        size_t deltas = 0;
        for (const auto& d : u.deltas) deltas += (d.mask & FieldPositionDelta) != 0;
        EXPECT_GT(deltas, u.deltas.size() / 2) << "a small motion travels as code deltas";
        const auto bytes = encodeFrame(u, kCtx);
        LightUpdate back;
        ASSERT_TRUE(decodePayload(std::span(bytes).subspan(kFrameHeaderBytes), back, kCtx));
        ASSERT_TRUE(table.apply(back, kCtx, why)) << why;
    }
    // The client is where the server is, code for code.
    const auto lights = table.lights();
    const auto want = test::gridVpls(500, 2.0f);
    ASSERT_EQ(lights.size(), want.size());
    for (size_t i = 0; i < want.size(); ++i)
        ASSERT_EQ(encodePosition(lights[i].position, kCtx.sceneBounds), encodePosition(want[i].position, kCtx.sceneBounds)) << i;

    // A client two moves behind does not hold the previous code: absolute positions for it.
    state.replace(test::gridVpls(500, 2.1f));
    const uint64_t behind = state.version();
    state.replace(test::gridVpls(500, 2.2f));
    state.replace(test::gridVpls(500, 2.3f));
    for (const auto& d : state.changesSince(behind - 1, true).deltas) EXPECT_FALSE(d.mask & FieldPositionDelta);
}

TEST(ProtocolExt, EncodedUpdatesAreSharedBetweenClientsAtTheSameVersion) {
    LightState state(kCtx);
    state.replace(test::gridVpls(300));
    const UpdateEncoding enc{true, true, false};
    const auto a = state.encodedChangesSince(0, enc);
    const auto b = state.encodedChangesSince(0, enc);
    EXPECT_EQ(a.get(), b.get()) << "one encoding for every client at the same version";
    state.replace(test::gridVpls(300, 1.0f));
    EXPECT_NE(state.encodedChangesSince(0, enc).get(), a.get()) << "a new version invalidates the cache";
}

TEST(ProtocolExt, BudgetClientGetsTheMostImportantLightsAndTracksChanges) {
    LightState state(kCtx);
    std::vector<Light> lights = test::gridVpls(1000);
    for (auto& l : lights) l.intensity = glm::vec3(static_cast<float>(l.id % 97) + 1.0f);
    lights[0].type = LightType::Point;  // a primary light: always first
    lights[0].intensity = glm::vec3(0.001f);
    state.replace(lights);
    const auto wanted = state.mostImportant(100);
    ASSERT_EQ(wanted.size(), 100u);
    EXPECT_TRUE(std::binary_search(wanted.begin(), wanted.end(), 0u)) << "primary lights are never cut";
    float weakestWanted = INFINITY, strongestCut = 0.0f;
    for (const auto& l : lights) {
        if (l.type != LightType::Vpl) continue;
        const float score = l.intensity.g * l.rangeMeters * l.rangeMeters;
        if (std::binary_search(wanted.begin(), wanted.end(), l.id)) weakestWanted = std::min(weakestWanted, score);
        else strongestCut = std::max(strongestCut, score);
    }
    EXPECT_GE(weakestWanted * 1.01f, strongestCut);

    LightTable table;
    std::string why;
    ASSERT_TRUE(table.apply(state.changesForSubset(0, {}, wanted, true), kCtx, why)) << why;
    EXPECT_EQ(table.size(), 100u);
    // The ranking changes: some lights leave the set, others join; the client follows exactly.
    for (auto& l : lights) l.intensity = glm::vec3(static_cast<float>((l.id * 7) % 89) + 1.0f);
    state.replace(lights);
    const auto wanted2 = state.mostImportant(100);
    ASSERT_TRUE(table.apply(state.changesForSubset(table.version(), wanted, wanted2, true), kCtx, why)) << why;
    std::vector<uint32_t> have;
    for (const auto& l : table.lights()) have.push_back(l.id);
    EXPECT_EQ(have, wanted2);
}

}  // namespace
}  // namespace lw
