// Golden byte vectors: the wire format, pinned forever (DESIGN.md, "Protocol"). If one of these fails,
// the format changed: that needs a kProtocolVersion bump and new vectors, never a silent re-pin.
#include <gtest/gtest.h>

#include "protocol/frame.h"
#include "tests/protocol/test_util.h"

namespace lw::protocol {
namespace {

using test::fromHex;
using test::toHex;

const Bounds kBounds{glm::vec3(-10.0f, -1.0f, -10.0f), glm::vec3(10.0f, 9.0f, 10.0f)};
const QuantizationContext kCtx{kBounds};

template <class M>
void expectGolden(const M& message, const std::string& hex, M& decoded) {
    const std::vector<uint8_t> frame = encodeFrame(message, kCtx);
    EXPECT_EQ(toHex(frame), hex) << "wire bytes changed";
    FrameReader reader;
    reader.feed(fromHex(hex));
    Frame f;
    ASSERT_EQ(reader.next(f), FrameReader::Status::Frame);
    ASSERT_TRUE(decode(f, decoded, kCtx));
    EXPECT_EQ(toHex(encodeFrame(decoded, kCtx)), hex) << "decoded golden re-encodes to the same bytes";
}

TEST(Golden, Hello) {
    Hello m;
    m.lightBudget = 4096;
    m.bandwidthBytesPerSecond = 1000000;
    m.capabilities = kCapabilityZstd;
    m.authToken = "secret";
    m.clientName = "es3-client";
    // len 34 | type 1 | "LWIR" | version 1 | varint 4096 | varint 1000000 | caps 1 (32 bits) |
    // token length 6 (9 bits) + pad | "secret" | name length 10 (7 bits) + pad | "es3-client"
    Hello d;
    expectGolden(m, "22000000014c57495201008020c0843d0100000006007365637265740a6573332d636c69656e74", d);
    EXPECT_EQ(d, m);
}

TEST(Golden, Welcome) {
    Welcome m;
    m.sceneBounds = kBounds;
    m.sceneHash = 0x0123456789abcdefull;
    m.tickHz = 30;
    m.serverName = "lightwire-server";
    Welcome d;
    expectGolden(m, "37000000020100000020c1000080bf000020c1000020410000104100002041efcdab89674523011e000000106c69676874776972652d736572766572", d);
    EXPECT_EQ(d, m);
}

TEST(Golden, ErrorMessage) {
    const ErrorMessage m{ErrorCode::VersionMismatch, "server speaks version 2"};
    ErrorMessage d;
    expectGolden(m, "1b000000060200170073657276657220737065616b732076657273696f6e2032", d);
    EXPECT_EQ(d, m);
}

TEST(Golden, Ack) {
    const Ack m{42};
    Ack d;  // len 1 | type 4 | varint 42
    expectGolden(m, "01000000042a", d);
    EXPECT_EQ(d, m);
}

TEST(Golden, KeepAlive) {
    const KeepAlive m{1234567890123ull};
    KeepAlive d;
    expectGolden(m, "0800000005cb04fb711f010000", d);
    EXPECT_EQ(d, m);
}

TEST(Golden, LightUpdate) {
    LightUpdate m;
    m.baseVersion = 6;
    m.version = 7;
    lw::Light vpl;
    vpl.id = 0;
    vpl.type = LightType::Vpl;
    vpl.position = glm::vec3(1.5f, 0.0f, -2.25f);
    vpl.direction = glm::vec3(0.0f, 1.0f, 0.0f);
    vpl.intensity = glm::vec3(0.5f, 0.25f, 0.125f);
    vpl.rangeMeters = 3.0f;
    lw::Light spot;
    spot.id = 1;
    spot.type = LightType::Spot;
    spot.position = glm::vec3(0.0f, 8.0f, 0.0f);
    spot.direction = glm::normalize(glm::vec3(0.3f, -1.0f, 0.2f));
    spot.intensity = glm::vec3(800.0f, 700.0f, 600.0f);
    spot.rangeMeters = 25.0f;
    spot.cosInner = 0.9f;
    spot.cosOuter = 0.75f;
    lw::Light moved;
    moved.id = 5;
    moved.position = glm::vec3(-9.0f, 2.0f, 9.5f);
    // Out of id order on purpose: the writer sorts.
    m.deltas = {LightDelta{5, FieldPosition, moved}, LightDelta{0, fieldsUsedBy(LightType::Vpl), vpl},
                LightDelta{1, kAllFields, spot}, LightDelta{300, FieldRemoved, lw::Light{.id = 300}}};
    LightUpdate d;
    expectGolden(m, "3400000003060704001fcf4c6a66cc8cfd9fff030404e475cafd0900d0cc1c0010335505b25796f945d1cc03e008083433343365e62b150004", d);
    EXPECT_EQ(d.baseVersion, 6u);
    EXPECT_EQ(d.version, 7u);
    ASSERT_EQ(d.deltas.size(), 4u);
    const uint32_t ids[] = {0, 1, 5, 300};
    const lw::Light* sent[] = {&vpl, &spot, &moved, nullptr};
    const uint8_t masks[] = {fieldsUsedBy(LightType::Vpl), kAllFields, FieldPosition, FieldRemoved};
    for (int i = 0; i < 4; ++i) {
        EXPECT_EQ(d.deltas[i].id, ids[i]);
        EXPECT_EQ(d.deltas[i].mask, masks[i]);
        if (!sent[i]) continue;
        const lw::Light q = quantized(*sent[i], kCtx);
        const lw::Light got = applyDelta(lw::Light{}, d.deltas[i]);
        const lw::Light want = applyDelta(lw::Light{}, LightDelta{ids[i], masks[i], q});
        EXPECT_EQ(got.type, want.type);
        EXPECT_EQ(got.position, want.position);
        EXPECT_EQ(got.direction, want.direction);
        EXPECT_EQ(got.intensity, want.intensity);
        EXPECT_NEAR(got.rangeMeters, want.rangeMeters, want.rangeMeters * 1e-6f);  // exp() from libm
        EXPECT_EQ(got.cosInner, want.cosInner);
        EXPECT_EQ(got.cosOuter, want.cosOuter);
    }
    // Values exactly representable on the wire come back exactly.
    EXPECT_EQ(d.deltas[0].value.direction, vpl.direction);
    EXPECT_EQ(d.deltas[0].value.intensity, vpl.intensity);
    EXPECT_EQ(d.deltas[1].value.intensity, spot.intensity);
}

}  // namespace
}  // namespace lw::protocol
