#include "server/light_state.h"

#include <random>

#include <gtest/gtest.h>

#include "client/net/light_table.h"
#include "protocol/frame.h"

namespace lw {
namespace {

const protocol::QuantizationContext kContext{protocol::Bounds{glm::vec3(-10.0f), glm::vec3(10.0f)}};

Light vpl(uint32_t id, glm::vec3 p) {
    Light l;
    l.id = id;
    l.type = LightType::Vpl;
    l.position = p;
    l.direction = {0, 1, 0};
    l.intensity = glm::vec3(0.5f);
    l.rangeMeters = 3.0f;
    return l;
}

// What a client ends up with after the update travels the wire.
protocol::LightUpdate overTheWire(const protocol::LightUpdate& u) {
    const auto bytes = protocol::encodeFrame(u, kContext);
    protocol::FrameReader reader;
    reader.feed(bytes);
    protocol::Frame frame;
    EXPECT_EQ(reader.next(frame), protocol::FrameReader::Status::Frame);
    protocol::LightUpdate out;
    EXPECT_TRUE(protocol::decode(frame, out, kContext));
    return out;
}

TEST(LightState, SnapshotThenOnlyWhatChanged) {
    LightState state(kContext);
    std::vector<Light> lights = {vpl(1, {0, 0, 0}), vpl(2, {1, 0, 0}), vpl(3, {2, 0, 0})};
    EXPECT_EQ(state.replace(lights), 3u);
    const uint64_t v1 = state.version();
    const auto snapshot = state.changesSince(0);
    ASSERT_EQ(snapshot.deltas.size(), 3u);
    for (const auto& d : snapshot.deltas) EXPECT_EQ(d.mask & protocol::FieldPosition, protocol::FieldPosition);

    lights[1].position.x += 0.5f;
    EXPECT_EQ(state.replace(lights), 1u);
    const auto delta = state.changesSince(v1);
    ASSERT_EQ(delta.deltas.size(), 1u);
    EXPECT_EQ(delta.deltas[0].id, 2u);
    EXPECT_EQ(delta.deltas[0].mask, protocol::FieldPosition);
    EXPECT_EQ(delta.baseVersion, v1);
}

TEST(LightState, WobbleBelowResolutionCostsNothing) {
    LightState state(kContext);
    std::vector<Light> lights = {vpl(1, {0.1f, 0.2f, 0.3f})};
    state.replace(lights);
    const uint64_t v = state.version();
    lights[0].position.x += 1e-6f;  // far below 20 m / 65535
    EXPECT_EQ(state.replace(lights), 0u);
    EXPECT_EQ(state.version(), v);
    EXPECT_TRUE(state.changesSince(v).deltas.empty());
}

TEST(LightState, RemovalsReachOnlyClientsThatSawTheLight) {
    LightState state(kContext);
    state.replace({vpl(1, {0, 0, 0}), vpl(2, {1, 0, 0})});
    const uint64_t v1 = state.version();
    state.replace({vpl(1, {0, 0, 0}), vpl(2, {1, 0, 0}), vpl(3, {1, 1, 0})});
    state.replace({vpl(1, {0, 0, 0})});  // 2 and 3 go; 3 was born after v1
    const auto u = state.changesSince(v1);
    ASSERT_EQ(u.deltas.size(), 1u);
    EXPECT_EQ(u.deltas[0].id, 2u);
    EXPECT_EQ(u.deltas[0].mask, protocol::FieldRemoved);
    EXPECT_EQ(state.changesSince(0).deltas.size(), 1u);  // a new client sees only light 1
    EXPECT_EQ(state.size(), 1u);
}

// Property: a client that acknowledges at random moments and applies what it is sent always ends up
// with exactly the server's (quantised) lights.
TEST(LightState, ClientsConvergeWhateverTheirPace) {
    std::mt19937 rng(42);
    std::uniform_real_distribution<float> u(-9.0f, 9.0f);
    LightState state(kContext);
    std::vector<Light> lights;
    for (uint32_t i = 0; i < 200; ++i) lights.push_back(vpl(i * 3 + 1, {u(rng), u(rng), u(rng)}));
    state.replace(lights);
    LightTable fast, slow;
    uint64_t fastAcked = 0, slowAcked = 0;
    std::string error;
    for (int tick = 0; tick < 60; ++tick) {
        for (auto& l : lights)
            if (rng() % 4 == 0) l.position += glm::vec3(u(rng), u(rng), u(rng)) * 0.01f;
        if (tick % 7 == 3) lights.erase(lights.begin() + static_cast<long>(rng() % lights.size()));
        if (tick % 5 == 1) lights.push_back(vpl(10000 + tick, {u(rng), 0, 0}));
        state.replace(lights);
        ASSERT_TRUE(fast.apply(overTheWire(state.changesSince(fastAcked)), error)) << error;
        fastAcked = state.version();
        if (tick % 9 == 0) {
            ASSERT_TRUE(slow.apply(overTheWire(state.changesSince(slowAcked)), error)) << error;
            slowAcked = state.version();
        }
    }
    ASSERT_TRUE(slow.apply(overTheWire(state.changesSince(slowAcked)), error)) << error;
    const auto expected = state.changesSince(0);
    for (LightTable* table : {&fast, &slow}) {
        uint64_t seen = 0;
        std::vector<Light> got;
        table->snapshotIfChanged(seen, got);
        ASSERT_EQ(got.size(), expected.deltas.size());
        for (size_t i = 0; i < got.size(); ++i) {
            EXPECT_EQ(got[i].id, expected.deltas[i].id);
            EXPECT_EQ(got[i].position, expected.deltas[i].value.position);
        }
    }
}

TEST(LightTable, RejectsDeltaAgainstAVersionItDoesNotHold) {
    LightState state(kContext);
    state.replace({vpl(1, {0, 0, 0})});
    const uint64_t v1 = state.version();
    state.replace({vpl(1, {1, 0, 0})});
    LightTable table;
    std::string error;
    EXPECT_FALSE(table.apply(state.changesSince(v1), error));
    EXPECT_NE(error.find("version"), std::string::npos);
    EXPECT_EQ(table.size(), 0u);
}

}  // namespace
}  // namespace lw
