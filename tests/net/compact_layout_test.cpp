// The compact update layout (kCapabilityFieldDeltas, messages.h): golden bytes that pin it, round
// trips, the one-encoding-per-value rules a reader enforces, and LightState's code changes landing
// the client on the server's codes exactly.
#include <random>

#include <gtest/gtest.h>

#include "client/net/light_table.h"
#include "protocol/frame.h"
#include "server/light_state.h"
#include "tests/net/net_test_util.h"
#include "tests/protocol/test_util.h"

namespace lw {
namespace {

using namespace protocol;
const QuantizationContext kCtx{lw::test::kTestBounds};

LightDelta moveOf(uint32_t id, PositionCodeDelta move) {
    LightDelta d;
    d.id = id;
    d.value.id = id;
    d.mask = FieldPositionDelta;
    d.positionDelta = move;
    return d;
}

std::vector<uint8_t> payloadOf(const std::vector<uint8_t>& frame) { return {frame.begin() + kFrameHeaderBytes, frame.end()}; }

bool decodeCompact(const std::vector<uint8_t>& payload, LightUpdate& out) { return decodePayload(payload, true, out, kCtx); }

TEST(CompactLayout, Golden) {
    LightUpdate u;
    u.compact = true;
    u.baseVersion = 4;
    u.version = 5;
    LightDelta brighter = moveOf(13, {5, 0, 0});
    brighter.mask |= FieldIntensity;
    brighter.codeDeltas = FieldIntensity;
    brighter.intensityDelta = {1, -1, 3};
    u.deltas = {moveOf(10, {2, -1, 0}), moveOf(11, {2, -1, 0}), brighter, moveOf(14, {2, -1, 0}),
                LightDelta{40, FieldRemoved, Light{.id = 40}}};
    const auto bytes = encodeFrame(u, kCtx);
    // header (len 18, type 8 = LightUpdateCompact) | base 4 | version 5 | count 5 | first id 10 | then bits:
    //   10: shape "0" new, "1" short form, 0001 (position delta) | position "0" new, x 00 0100, y 00 0001, z 00 0000
    //   11: id "1" dense | shape "1" known, "0" the last | position "1" known, "0" the last
    //   13: id "0" gap, class 00, gap 0 (1 bit) | shape "0" new, "1" short, 0101, intensity "1" as change |
    //       intensity r 00 0010, g 00 0001, b 00 0110 | position "0" new, x 00 1010, y 00 0000, z 00 0000
    //   14: id "1" | shape "1" "1": the one before the last | position "1" "1": the one before the last
    //   40: id "0", class 10, gap 24 (12 bits) | shape "0" new, "0" long form, 1000 0000 (removed)
    // (values in the order written; the stream puts each value's least significant bit first)
    EXPECT_EQ(protocol::test::toHex(bytes), "12000000080405050a068800165811028302c027060008") << protocol::test::toHex(bytes);
    LightUpdate back;
    ASSERT_TRUE(decode(Frame{MessageType::LightUpdateCompact, payloadOf(bytes)}, back, kCtx));
    EXPECT_TRUE(back.compact);
    ASSERT_EQ(back.deltas.size(), 5u);
    for (size_t i = 0; i < 5; ++i) {
        EXPECT_EQ(back.deltas[i].id, u.deltas[i].id);
        EXPECT_EQ(back.deltas[i].mask, u.deltas[i].mask);
        EXPECT_EQ(back.deltas[i].codeDeltas, u.deltas[i].codeDeltas);
        if (u.deltas[i].mask & FieldPositionDelta) {
            EXPECT_EQ(back.deltas[i].positionDelta, u.deltas[i].positionDelta) << i;
        }
    }
    EXPECT_EQ(back.deltas[2].intensityDelta, brighter.intensityDelta);
    // The same payload is not a base-layout update: the frame type decides.
    EXPECT_FALSE(decode(Frame{MessageType::LightUpdate, payloadOf(bytes)}, back, kCtx));
}

TEST(CompactLayout, RoundTripsEveryFieldAndMatchesTheBaseLayout) {
    std::mt19937 rng(11);
    std::uniform_int_distribution<int> small(-300, 300), any(-32768, 32767);
    for (int round = 0; round < 300; ++round) {
        LightUpdate base = protocol::test::randomUpdate(rng, kCtx.sceneBounds, 1 + rng() % 200);
        // Turn some deltas into code changes and repeated moves, as a moving light's VPLs look.
        LightUpdate compact = base;
        compact.compact = true;
        for (auto& d : compact.deltas) {
            if (d.mask & FieldRemoved) continue;
            if (rng() % 3 == 0) {
                d.mask = static_cast<uint8_t>((d.mask & ~FieldPosition) | FieldPositionDelta);
                d.positionDelta = rng() % 2 ? PositionCodeDelta{3, -7, 0} : PositionCodeDelta{static_cast<int16_t>(small(rng)), 0, 1};
            }
            const auto pick = [&] { return static_cast<int16_t>(rng() % 4 == 0 ? any(rng) : small(rng)); };
            if ((d.mask & FieldDirection) && rng() % 2) d.codeDeltas |= FieldDirection, d.directionDelta = {pick(), pick()};
            if ((d.mask & FieldIntensity) && rng() % 2) d.codeDeltas |= FieldIntensity, d.intensityDelta = {pick(), pick(), pick()};
            if ((d.mask & FieldRange) && rng() % 2) d.codeDeltas |= FieldRange, d.rangeDelta = pick();
        }
        const auto bytes = encodeFrame(compact, kCtx);
        ASSERT_FALSE(bytes.empty());
        ASSERT_EQ(bytes[4], static_cast<uint8_t>(MessageType::LightUpdateCompact));
        LightUpdate back;
        ASSERT_TRUE(decodeCompact(payloadOf(bytes), back));
        ASSERT_EQ(back.deltas.size(), compact.deltas.size());
        std::vector<LightDelta> sorted = compact.deltas;
        std::sort(sorted.begin(), sorted.end(), [](const LightDelta& a, const LightDelta& b) { return a.id < b.id; });
        for (size_t i = 0; i < sorted.size(); ++i) {
            const LightDelta &want = sorted[i], &got = back.deltas[i];
            ASSERT_EQ(got.id, want.id);
            ASSERT_EQ(got.mask, want.mask);
            ASSERT_EQ(got.codeDeltas, want.codeDeltas);
            if (want.mask & FieldPositionDelta) {
                ASSERT_EQ(got.positionDelta, want.positionDelta);
            }
            if (want.codeDeltas & FieldDirection) {
                ASSERT_EQ(got.directionDelta, want.directionDelta);
            }
            if (want.codeDeltas & FieldIntensity) {
                ASSERT_EQ(got.intensityDelta, want.intensityDelta);
            }
            if (want.codeDeltas & FieldRange) {
                ASSERT_EQ(got.rangeDelta, want.rangeDelta);
            }
        }
        // Without code changes the compact layout carries the same values as the base one.
        LightUpdate plain = base;
        plain.compact = true;
        LightUpdate fromBase, fromCompact;
        const auto baseBytes = encodeFrame(base, kCtx), compactBytes = encodeFrame(plain, kCtx);
        ASSERT_TRUE(decodePayload(payloadOf(baseBytes), fromBase, kCtx));
        ASSERT_TRUE(decodeCompact(payloadOf(compactBytes), fromCompact));
        ASSERT_EQ(fromBase.deltas.size(), fromCompact.deltas.size());
        for (size_t i = 0; i < fromBase.deltas.size(); ++i) {
            const Light a = applyDelta(Light{}, fromBase.deltas[i], kCtx), b = applyDelta(Light{}, fromCompact.deltas[i], kCtx);
            ASSERT_EQ(a.position, b.position);
            ASSERT_EQ(a.direction, b.direction);
            ASSERT_EQ(a.intensity, b.intensity);
            ASSERT_EQ(a.rangeMeters, b.rangeMeters);
            ASSERT_EQ(a.type, b.type);
        }
    }
}

// Writes a compact payload bit by bit, to build encodings a correct writer never produces.
struct RawCompact {
    std::vector<uint8_t> bytes;
    WriteStream stream{bytes};
    RawCompact(uint64_t count, uint64_t firstId) {
        uint64_t base = 1, version = 2;
        stream.serializeVarint(base);
        stream.serializeVarint(version);
        stream.serializeVarint(count);
        stream.serializeVarint(firstId);
    }
    RawCompact& bits(uint32_t value, int n) {
        stream.serializeBits(value, n);
        return *this;
    }
    // A new shape in the short form holding only FieldPositionDelta, then a new move {x/2, 0, 0}.
    RawCompact& newMove(uint32_t x = 2) {
        bits(0, 1).bits(1, 1).bits(1, 4);  // shape: new, short form, 0001
        return fullMove(x);
    }
    RawCompact& fullMove(uint32_t x) { return bits(0, 1).bits(0, 2).bits(x, 4).bits(0, 2).bits(0, 4).bits(0, 2).bits(0, 4); }
    std::vector<uint8_t> done() { return bytes; }
};

TEST(CompactLayout, ReaderEnforcesOneEncodingPerValue) {
    LightUpdate out;
    // Well formed: two dense deltas, the second repeating shape and move.
    ASSERT_TRUE(decodeCompact(RawCompact(2, 0).newMove().bits(1, 1).bits(1, 1).bits(0, 1).bits(1, 1).bits(0, 1).done(), out));
    EXPECT_EQ(out.deltas[1].positionDelta, (PositionCodeDelta{1, 0, 0}));
    // The first delta cannot repeat a shape.
    EXPECT_FALSE(decodeCompact(RawCompact(1, 0).bits(1, 1).bits(0, 1).done(), out));
    // A repeated shape sent as new.
    EXPECT_FALSE(decodeCompact(RawCompact(2, 0).newMove().bits(1, 1).newMove(4).done(), out));
    // "The one before the last" when only one shape is known.
    EXPECT_FALSE(decodeCompact(RawCompact(2, 0).newMove().bits(1, 1).bits(1, 1).bits(1, 1).done(), out));
    // A mask the short form holds, sent in the long form.
    EXPECT_FALSE(decodeCompact(RawCompact(1, 0).bits(0, 1).bits(0, 1).bits(FieldPositionDelta, 8).fullMove(2).done(), out));
    // The short form with no field (mask 0 has the long form).
    EXPECT_FALSE(decodeCompact(RawCompact(1, 0).bits(0, 1).bits(1, 1).bits(0, 4).done(), out));
    // A repeated move sent in full.
    EXPECT_FALSE(decodeCompact(RawCompact(2, 0).newMove().bits(1, 1).bits(1, 1).bits(0, 1).fullMove(2).done(), out));
    ASSERT_TRUE(decodeCompact(RawCompact(2, 0).newMove().bits(1, 1).bits(1, 1).bits(0, 1).fullMove(4).done(), out)) << "a new move is fine";
    // "The move before the last" when only one is known.
    EXPECT_FALSE(decodeCompact(RawCompact(2, 0).newMove().bits(1, 1).bits(1, 1).bits(0, 1).bits(1, 1).bits(1, 1).done(), out));
    // An id gap in a larger class than it needs: gap 0 in class 01 (4 bits).
    EXPECT_FALSE(decodeCompact(RawCompact(2, 0).newMove().bits(0, 1).bits(1, 2).bits(0, 4).bits(1, 1).bits(0, 1).bits(1, 1).bits(0, 1).done(), out));
    ASSERT_TRUE(decodeCompact(RawCompact(2, 0).newMove().bits(0, 1).bits(0, 2).bits(0, 1).bits(1, 1).bits(0, 1).bits(1, 1).bits(0, 1).done(), out));
    EXPECT_EQ(out.deltas[1].id, 2u) << "gap 0 after id 0: id 2";
    // Code changes for a field the mask does not hold cannot be written.
    LightUpdate bad;
    bad.compact = true;
    bad.version = 1;
    LightDelta d = moveOf(0, {1, 0, 0});
    d.codeDeltas = FieldIntensity;
    bad.deltas = {d};
    EXPECT_TRUE(encodeFrame(bad, kCtx).empty());
    // ... and none at all in the base layout.
    d.mask |= FieldIntensity;
    bad.deltas = {d};
    EXPECT_FALSE(encodeFrame(bad, kCtx).empty());
    bad.compact = false;
    EXPECT_TRUE(encodeFrame(bad, kCtx).empty());
    // Hostile code changes clamp into the field's codes: every decoded value stays valid.
    d.codeDeltas = kCodeDeltaFields;
    d.mask = kCodeDeltaFields;
    d.directionDelta = {32767, -32768};
    d.intensityDelta = {32767, -32768, 511};
    d.rangeDelta = -32768;
    const Light hostile = applyDelta(lw::test::gridVpl(0), d, kCtx);
    EXPECT_NEAR(glm::length(hostile.direction), 1.0f, 1e-5f);
    EXPECT_TRUE(std::isfinite(hostile.intensity.r) && std::isfinite(hostile.intensity.g) && hostile.intensity.b >= 0.0f);
    EXPECT_TRUE(std::isfinite(hostile.rangeMeters) && hostile.rangeMeters > 0.0f);
}

TEST(CompactLayout, LightStateCodeChangesLandOnTheServersCodes) {
    // VPLs whose positions, normals, brightness and ranges all drift a little each step, as when a
    // primary light moves: the client, one version behind each time, must hold exactly the server's
    // quantised lights, and most changes must travel as code changes.
    const auto lightsAt = [](int step) {
        std::vector<Light> lights = lw::test::gridVpls(400, 0.1f * static_cast<float>(step));
        for (auto& l : lights) {
            const float s = 0.01f * static_cast<float>(step) + 0.001f * static_cast<float>(l.id);
            l.direction = glm::normalize(glm::vec3(std::sin(s), 1.0f, std::cos(s) * 0.3f));
            l.intensity *= 1.0f + 0.03f * std::sin(0.7f * static_cast<float>(step) + static_cast<float>(l.id));
            l.rangeMeters *= 1.0f + 0.02f * std::cos(0.5f * static_cast<float>(step) + static_cast<float>(l.id));
        }
        return lights;
    };
    LightState state(kCtx);
    LightTable table;
    std::string why;
    state.replace(lightsAt(0));
    size_t codeChanges[3] = {}, changedFields[3] = {};
    size_t compactBytes = 0, baseBytes = 0;
    for (int step = 0; step <= 30; ++step) {
        if (step > 0) state.replace(lightsAt(step));
        const LightUpdate u = state.changesSince(table.version(), true, true);
        for (const auto& d : u.deltas) {
            int f = 0;
            for (uint8_t field : {FieldDirection, FieldIntensity, FieldRange}) {
                changedFields[f] += (d.mask & field) != 0;
                codeChanges[f] += (d.codeDeltas & field) != 0;
                ++f;
            }
        }
        const auto bytes = encodeFrame(u, kCtx);
        ASSERT_FALSE(bytes.empty());
        if (step > 0) {
            compactBytes += bytes.size();
            baseBytes += encodeFrame(state.changesSince(table.version(), true, false), kCtx).size();
        }
        LightUpdate back;
        ASSERT_TRUE(decode(Frame{static_cast<MessageType>(bytes[4]), payloadOf(bytes)}, back, kCtx));
        ASSERT_TRUE(table.apply(back, kCtx, why)) << why;
        // Code for code: the table equals the server's solution as a snapshot would give it.
        LightTable fresh;
        ASSERT_TRUE(fresh.apply(state.changesSince(0), kCtx, why)) << why;
        const auto got = table.lights(), want = fresh.lights();
        ASSERT_EQ(got.size(), want.size());
        for (size_t i = 0; i < got.size(); ++i) {
            ASSERT_EQ(got[i].position, want[i].position) << "step " << step << " light " << i;
            ASSERT_EQ(got[i].direction, want[i].direction) << "step " << step << " light " << i;
            ASSERT_EQ(got[i].intensity, want[i].intensity) << "step " << step << " light " << i;
            ASSERT_EQ(got[i].rangeMeters, want[i].rangeMeters) << "step " << step << " light " << i;
        }
    }
    for (int f = 0; f < 3; ++f) {
        EXPECT_GT(changedFields[f], 0u) << f;
        EXPECT_GT(codeChanges[f] * 2, changedFields[f]) << "field " << f << ": most small changes go as code changes";
    }
    EXPECT_LT(compactBytes, baseBytes);
    std::printf("compact layout: %zu bytes for 30 steps of 400 drifting VPLs, base layout %zu\n", compactBytes, baseBytes);

    // A client two versions behind holds the previous code only of fields that did not change in the
    // first of the two steps: code changes for those, whole values for the rest, and it still lands
    // on the server's codes.
    ASSERT_EQ(table.version(), state.version());
    state.replace(lightsAt(31));
    state.replace(lightsAt(32));
    const auto bytes = encodeFrame(state.changesSince(table.version(), true, true), kCtx);
    LightUpdate back;
    ASSERT_TRUE(decode(Frame{MessageType::LightUpdateCompact, payloadOf(bytes)}, back, kCtx));
    ASSERT_TRUE(table.apply(back, kCtx, why)) << why;
    LightTable fresh;
    ASSERT_TRUE(fresh.apply(state.changesSince(0), kCtx, why)) << why;
    const auto got = table.lights(), want = fresh.lights();
    for (size_t i = 0; i < got.size(); ++i) {
        ASSERT_EQ(got[i].position, want[i].position) << i;
        ASSERT_EQ(got[i].direction, want[i].direction) << i;
        ASSERT_EQ(got[i].intensity, want[i].intensity) << i;
        ASSERT_EQ(got[i].rangeMeters, want[i].rangeMeters) << i;
    }
}

TEST(CompactLayout, WorstCaseDeltaStaysWithinItsBound) {
    // The longest delta the compact layout can carry: a sparse id, a new long-form shape with every
    // field, a new position delta and code changes all in the widest class.
    LightUpdate one;
    one.compact = true;
    one.version = 1;
    one.deltas = {moveOf(0, {1, 0, 0})};
    LightUpdate two = one;
    LightDelta worst = moveOf(UINT32_MAX, {-32768, 32767, -30000});
    worst.mask = FieldType | FieldPositionDelta | FieldDirection | FieldIntensity | FieldRange | FieldCone;
    worst.codeDeltas = kCodeDeltaFields;
    worst.directionDelta = {-32768, 32767};
    worst.intensityDelta = {-32768, 32767, -32768};
    worst.rangeDelta = 32767;
    worst.value.type = LightType::Spot;
    two.deltas.push_back(worst);
    const size_t bits = measureBits(two, kCtx) - measureBits(one, kCtx);
    EXPECT_LE(bits, static_cast<size_t>(kMaxCompactLightDeltaBits));
    EXPECT_GE(bits + 8, static_cast<size_t>(kMaxCompactLightDeltaBits)) << "the bound is close to tight";
    EXPECT_GT(safeDeltasPerPart(true), 130000u);
}

TEST(CompactLayout, OnlyForClientsThatAskForIt) {
    LightState state(kCtx);
    state.replace(lw::test::gridVpls(50));
    const uint64_t v = state.version();
    state.replace(lw::test::gridVpls(50, 0.5f));
    const auto plain = state.encodedChangesSince(v, encodingFor(kCapabilityPositionDelta));
    const auto compact = state.encodedChangesSince(v, encodingFor(kKnownCapabilities));
    ASSERT_TRUE(plain && compact);
    EXPECT_EQ((*plain->frames[0])[4], static_cast<uint8_t>(MessageType::LightUpdate));
    EXPECT_EQ((*compact->frames[0])[4], static_cast<uint8_t>(MessageType::LightUpdateCompact));
    EXPECT_LT(compact->bytes, plain->bytes);
}

}  // namespace
}  // namespace lw
