#include "protocol/messages.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <random>

#include "protocol/frame.h"
#include "tests/protocol/test_util.h"

namespace lw::protocol {
namespace {

using test::randomLight;
using test::randomUpdate;

const QuantizationContext kCtx{Bounds{glm::vec3(-50.0f, -5.0f, -50.0f), glm::vec3(50.0f, 20.0f, 50.0f)}};

std::string randomString(std::mt19937& rng, size_t maxLength) {
    std::string s(rng() % (maxLength + 1), '\0');
    for (char& c : s) c = static_cast<char>(rng());
    return s;
}

template <class M>
M roundTrip(const M& in, const QuantizationContext& ctx = kCtx) {
    const std::vector<uint8_t> frame = encodeFrame(in, ctx);
    EXPECT_FALSE(frame.empty());
    EXPECT_EQ(frame.size(), kFrameHeaderBytes + (measureBits(in, ctx) + 7) / 8) << "measure agrees with write";
    M out{};
    EXPECT_TRUE(decodePayload(std::span(frame).subspan(kFrameHeaderBytes), out, ctx));
    return out;
}

// Compare the fields `mask` says were sent: the decoded light must equal what quantized() predicts.
void expectSentFieldsMatch(const lw::Light& got, const lw::Light& sent, uint8_t mask) {
    const lw::Light q = quantized(sent, kCtx);
    if (mask & FieldType) {
        EXPECT_EQ(got.type, q.type);
    }
    if (mask & FieldPosition) {
        EXPECT_EQ(got.position, q.position);
    }
    if (mask & FieldDirection) {
        EXPECT_EQ(got.direction, q.direction);
    }
    if (mask & FieldIntensity) {
        EXPECT_EQ(got.intensity, q.intensity);
    }
    if (mask & FieldRange) {
        EXPECT_EQ(got.rangeMeters, q.rangeMeters);
    }
    if (mask & FieldCone) {
        EXPECT_EQ(got.cosInner, q.cosInner);
        EXPECT_EQ(got.cosOuter, q.cosOuter);
    }
}

TEST(Messages, SmallMessagesRoundTripRandomised) {
    std::mt19937 rng(2024);
    for (int i = 0; i < 2000; ++i) {
        Hello hello;
        hello.magic = rng() % 2 ? kMagic : static_cast<uint32_t>(rng());
        hello.version = static_cast<uint16_t>(rng());
        hello.lightBudget = static_cast<uint32_t>(rng()) >> (rng() % 32);
        hello.bandwidthBytesPerSecond = static_cast<uint32_t>(rng());
        hello.capabilities = static_cast<uint32_t>(rng());
        hello.authToken = randomString(rng, kMaxAuthTokenLength);
        hello.clientName = randomString(rng, kMaxClientNameLength);
        EXPECT_EQ(roundTrip(hello), hello);

        Welcome welcome;
        welcome.version = static_cast<uint16_t>(rng());
        welcome.sceneBounds = Bounds{glm::vec3(-float(rng() % 1000)), glm::vec3(float(rng() % 1000))};
        welcome.sceneHash = uint64_t{rng()} << 32 | rng();
        welcome.tickHz = static_cast<uint32_t>(rng());
        welcome.serverName = randomString(rng, kMaxServerNameLength);
        EXPECT_EQ(roundTrip(welcome), welcome);

        ErrorMessage error;
        error.code = static_cast<ErrorCode>(rng() % 65536);
        error.text = randomString(rng, kMaxErrorTextLength);
        EXPECT_EQ(roundTrip(error), error);

        Ack ack{uint64_t{rng()} << (rng() % 33)};
        EXPECT_EQ(roundTrip(ack), ack);
        KeepAlive keepAlive{uint64_t{rng()} << 32 | rng()};
        EXPECT_EQ(roundTrip(keepAlive), keepAlive);
    }
}

TEST(Messages, LightUpdateRoundTripsRandomised) {
    std::mt19937 rng(77);
    for (int i = 0; i < 300; ++i) {
        const LightUpdate in = randomUpdate(rng, kCtx.sceneBounds, rng() % 200);
        const LightUpdate out = roundTrip(in);
        EXPECT_EQ(out.baseVersion, in.baseVersion);
        EXPECT_EQ(out.version, in.version);
        ASSERT_EQ(out.deltas.size(), in.deltas.size());
        std::vector<LightDelta> sorted = in.deltas;
        std::sort(sorted.begin(), sorted.end(), [](const LightDelta& a, const LightDelta& b) { return a.id < b.id; });
        for (size_t d = 0; d < sorted.size(); ++d) {
            ASSERT_EQ(out.deltas[d].id, sorted[d].id) << "written in id order";
            ASSERT_EQ(out.deltas[d].mask, sorted[d].mask);
            ASSERT_EQ(out.deltas[d].value.id, sorted[d].id);
            expectSentFieldsMatch(out.deltas[d].value, sorted[d].value, sorted[d].mask);
        }
    }
}

TEST(Messages, DecodedLightsAreWithinEveryStatedBound) {
    std::mt19937 rng(99);
    const glm::vec3 posBound = positionMaxError(kCtx.sceneBounds);
    for (int i = 0; i < 20000; ++i) {
        const lw::Light in = randomLight(rng, kCtx.sceneBounds, static_cast<uint32_t>(i));
        LightUpdate update;
        update.version = 1;
        update.deltas.push_back(LightDelta{in.id, kAllFields, in});
        const LightUpdate out = roundTrip(update);
        ASSERT_EQ(out.deltas.size(), 1u);
        const lw::Light& d = out.deltas[0].value;
        EXPECT_EQ(d.type, in.type);
        for (int a = 0; a < 3; ++a) ASSERT_LE(std::abs(d.position[a] - in.position[a]), posBound[a]);
        const float angle = std::acos(std::clamp(glm::dot(glm::dvec3(d.direction), glm::dvec3(in.direction)), -1.0, 1.0));
        ASSERT_LE(angle, octMaxAngularErrorRadians(kDirectionBitsPerAxis) + 1e-3f);
        const glm::vec3 clamped = clampRgb9e5Input(in.intensity);
        for (int c = 0; c < 3; ++c) ASSERT_LE(std::abs(d.intensity[c] - clamped[c]), rgb9e5MaxAbsError(clamped));
        const float r = std::clamp(in.rangeMeters, kRangeMinMeters, kRangeMaxMeters);
        ASSERT_LE(std::abs(d.rangeMeters - r) / r, kRangeMaxRelativeError);
        ASSERT_LE(std::abs(d.cosInner - in.cosInner), 1.0f / 8192.0f + 1e-7f);
        ASSERT_LE(std::abs(d.cosOuter - in.cosOuter), 1.0f / 8192.0f + 1e-7f);
    }
}

TEST(Messages, BytesPerFullVplRecord) {
    std::mt19937 rng(1);
    LightUpdate update;
    update.version = 1;
    for (uint32_t id = 0; id < 4096; ++id) {
        lw::Light vpl = randomLight(rng, kCtx.sceneBounds, id);
        vpl.type = LightType::Vpl;
        update.deltas.push_back(LightDelta{id, fieldsUsedBy(LightType::Vpl), vpl});
    }
    const size_t bits = measureBits(update, kCtx);
    // 1 dense-id bit + 8 mask + 2 type + 48 position + 24 direction + 32 intensity + 16 range = 131.
    const size_t header = measureBits(LightUpdate{0, 1, {}}, kCtx);
    // Beyond the records: the first id is a varint (8 bits, not 1) and the count 4096 takes 16 bits, not 8.
    EXPECT_EQ(bits - header, 4096u * 131u + 7u + 8u);
    std::printf("full VPL record: %.4f bytes/light (4096-VPL snapshot: %zu payload bytes)\n",
                double(bits) / 8.0 / 4096.0, (bits + 7) / 8);
}

TEST(Messages, WriterRejectsInvalidMessages) {
    LightUpdate dup;
    dup.version = 1;
    dup.deltas = {LightDelta{5, FieldType, lw::Light{.id = 5}}, LightDelta{5, FieldType, lw::Light{.id = 5}}};
    EXPECT_TRUE(encodeFrame(dup, kCtx).empty()) << "duplicate ids";

    LightUpdate mismatched;
    mismatched.version = 1;
    mismatched.deltas = {LightDelta{5, FieldType, lw::Light{.id = 6}}};
    EXPECT_TRUE(encodeFrame(mismatched, kCtx).empty()) << "value.id != id";

    LightUpdate badMask;
    badMask.version = 1;
    badMask.deltas = {LightDelta{1, FieldRemoved | FieldType, lw::Light{.id = 1}}};
    EXPECT_TRUE(encodeFrame(badMask, kCtx).empty());
    badMask.deltas[0].mask = FieldPosition | FieldPositionDelta;
    EXPECT_TRUE(encodeFrame(badMask, kCtx).empty()) << "absolute and delta position together";

    LightUpdate badVersion{5, 5, {}};
    EXPECT_TRUE(encodeFrame(badVersion, kCtx).empty()) << "version must pass baseVersion";

    Hello hello;
    hello.authToken = std::string(kMaxAuthTokenLength + 1, 'a');
    EXPECT_TRUE(encodeFrame(hello).empty());
    EXPECT_EQ(measureBits(hello, kCtx), 0u);

    Welcome welcome;
    welcome.sceneBounds = Bounds{glm::vec3(1.0f), glm::vec3(0.0f)};
    EXPECT_TRUE(encodeFrame(welcome).empty()) << "invalid bounds";

    std::vector<uint8_t> out = {1, 2, 3};
    EXPECT_FALSE(appendFrame(out, hello));
    EXPECT_EQ(out, (std::vector<uint8_t>{1, 2, 3})) << "failed append leaves the buffer as it was";
}

TEST(Messages, HelloPreambleTellsVersionMismatchFromGarbage) {
    Hello hello;
    std::vector<uint8_t> frame = encodeFrame(hello);
    std::span<const uint8_t> payload = std::span(frame).subspan(kFrameHeaderBytes);
    EXPECT_EQ(checkHelloPreamble(payload), ErrorCode::None);
    // The first 4 payload bytes are "LWIR" on the wire.
    EXPECT_EQ(std::string(payload.begin(), payload.begin() + 4), "LWIR");

    Hello future = hello;
    future.version = kProtocolVersion + 1;
    frame = encodeFrame(future);
    // A future Hello's tail may be anything: only the preamble is read.
    frame.resize(kFrameHeaderBytes + 6);
    frame.push_back(0xff);
    EXPECT_EQ(checkHelloPreamble(std::span(frame).subspan(kFrameHeaderBytes)), ErrorCode::VersionMismatch);

    const std::vector<uint8_t> http = {'G', 'E', 'T', ' ', '/', ' ', 'H'};
    EXPECT_EQ(checkHelloPreamble(http), ErrorCode::BadMagic);
    EXPECT_EQ(checkHelloPreamble(std::span(http).first(3)), ErrorCode::MalformedFrame);
}

TEST(Messages, DiffMaskIgnoresSubResolutionWobble) {
    std::mt19937 rng(5);
    for (int i = 0; i < 5000; ++i) {
        const lw::Light a = quantized(randomLight(rng, kCtx.sceneBounds, 1), kCtx);
        EXPECT_EQ(diffMask(a, a, kCtx), 0);
        lw::Light wobble = a;
        wobble.position += glm::vec3(1e-4f * (positionMaxError(kCtx.sceneBounds).x));
        wobble.intensity *= 1.0f + 1e-5f;
        wobble.rangeMeters *= 1.0f + 1e-6f;
        wobble.cosInner += 1e-6f;
        EXPECT_EQ(diffMask(a, wobble, kCtx), 0) << i;
        EXPECT_EQ(diffMask(a, quantized(a, kCtx), kCtx), 0) << "quantized() is idempotent";
    }
    lw::Light a{};
    lw::Light b = a;
    b.position.x += 1.0f;
    b.type = LightType::Spot;
    b.cosOuter = 0.5f;
    EXPECT_EQ(diffMask(a, b, kCtx), FieldPosition | FieldType | FieldCone);
}

TEST(Messages, ApplyingDiffReproducesTheQuantisedTarget) {
    std::mt19937 rng(6);
    for (int i = 0; i < 5000; ++i) {
        const lw::Light before = randomLight(rng, kCtx.sceneBounds, 9);
        lw::Light after = randomLight(rng, kCtx.sceneBounds, 9);
        if (rng() % 2) after.position = before.position;
        if (rng() % 2) after.intensity = before.intensity;
        const uint8_t mask = diffMask(before, after, kCtx);
        LightUpdate update{1, 2, {LightDelta{9, mask, after}}};
        const LightUpdate received = roundTrip(update);
        ASSERT_EQ(received.deltas.size(), 1u);
        const lw::Light client = applyDelta(quantized(before, kCtx), received.deltas[0]);
        EXPECT_EQ(diffMask(client, after, kCtx), 0);
        const lw::Light expect = quantized(after, kCtx);
        EXPECT_EQ(client.position, expect.position);
        EXPECT_EQ(client.intensity, expect.intensity);
        EXPECT_EQ(client.direction, expect.direction);
        EXPECT_EQ(client.rangeMeters, expect.rangeMeters);
    }
    lw::Light old{};
    old.id = 3;
    old.position = glm::vec3(1.0f);
    LightDelta removed{3, FieldRemoved, lw::Light{.id = 3}};
    EXPECT_EQ(applyDelta(old, removed).position, old.position) << "removal leaves the light to the caller";
}

TEST(Messages, FieldsUsedByTypes) {
    EXPECT_EQ(fieldsUsedBy(LightType::Spot), kAllFields);
    EXPECT_EQ(fieldsUsedBy(LightType::Vpl) & FieldCone, 0);
    EXPECT_EQ(fieldsUsedBy(LightType::Directional) & FieldPosition, 0);
    EXPECT_EQ(fieldsUsedBy(LightType::Point) & FieldDirection, 0);
}

TEST(Messages, DeltaIdsAtTheEdgesOfUint32) {
    LightUpdate update;
    update.version = 1;
    for (uint32_t id : {0u, 1u, 2u, 1000u, UINT32_MAX - 1, UINT32_MAX}) {
        update.deltas.push_back(LightDelta{id, FieldRemoved, lw::Light{.id = id}});
    }
    const LightUpdate out = roundTrip(update);
    ASSERT_EQ(out.deltas.size(), update.deltas.size());
    for (size_t i = 0; i < out.deltas.size(); ++i) EXPECT_EQ(out.deltas[i].id, update.deltas[i].id);
}

TEST(Messages, ToStringCoversEveryCode) {
    for (int c = 0; c <= 11; ++c) EXPECT_STRNE(toString(static_cast<ErrorCode>(c)), "unknown");
    EXPECT_STREQ(toString(static_cast<ErrorCode>(999)), "unknown");
    for (int t = 1; t <= 7; ++t) EXPECT_STRNE(toString(static_cast<MessageType>(t)), "unknown");
}

}  // namespace
}  // namespace lw::protocol
