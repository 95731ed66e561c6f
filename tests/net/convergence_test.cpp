// Clients behind a fault-injection proxy (drops, stalls, truncated frames, a throttled link) while
// the lights keep moving: once the faults stop, every client's light table equals the server's
// solution within the quantisation bounds (issue 4, "Tests"). NetClient and LightTable are the real
// client code; the server is the real LightingServer/Session code in-process on animated synthetic
// VPLs (2 cm orbits, as VPLs move when their light moves a little).
#include <gtest/gtest.h>

#include "client/net/net_client.h"
#include "tests/net/fault_proxy.h"
#include "tests/net/net_test_util.h"

namespace lw {
namespace {

using namespace std::chrono_literals;

constexpr size_t kLights = 2000;

void expectTableMatches(const LightTable& table, float t, const char* who) {
    const auto lights = table.lights();
    const auto want = test::gridVpls(kLights, t);
    ASSERT_EQ(lights.size(), want.size()) << who;
    const glm::vec3 posError = protocol::positionMaxError(test::kTestBounds);
    for (size_t i = 0; i < want.size(); ++i) {
        const Light& got = lights[i];
        ASSERT_EQ(got.id, want[i].id) << who;
        for (int a = 0; a < 3; ++a) ASSERT_NEAR(got.position[a], want[i].position[a], posError[a] * 1.001f) << who << " light " << i;
        ASSERT_LE(std::acos(glm::clamp(glm::dot(got.direction, want[i].direction), -1.0f, 1.0f)),
                  protocol::octMaxAngularErrorRadians(protocol::kDirectionBitsPerAxis))
            << who << " light " << i;
        const glm::vec3 clamped = protocol::clampRgb9e5Input(want[i].intensity);
        for (int c = 0; c < 3; ++c) ASSERT_NEAR(got.intensity[c], clamped[c], protocol::rgb9e5MaxAbsError(clamped)) << who;
        ASSERT_NEAR(got.rangeMeters, want[i].rangeMeters, want[i].rangeMeters * protocol::kRangeMaxRelativeError) << who;
    }
}

TEST(Convergence, ClientsBehindAFaultyNetworkConvergeOnceFaultsStop) {
    test::TestServer server(test::gridVpls(kLights, 0.0f));
    test::FaultProxy proxy(server.port(), 1234);
    constexpr int kClients = 6;
    std::vector<std::unique_ptr<LightTable>> tables;
    std::vector<std::unique_ptr<NetClient>> clients;
    for (int i = 0; i < kClients; ++i) {
        NetClientOptions o;
        o.port = proxy.port();
        o.minBackoff = 20ms;
        o.maxBackoff = 300ms;
        o.serverSilenceTimeout = 2000ms;
        // Half the clients speak the base protocol only: absolute positions, no parts.
        if (i % 2) o.capabilities = 0;
        o.clientName = "faulty-" + std::to_string(i);
        tables.push_back(std::make_unique<LightTable>());
        clients.push_back(std::make_unique<NetClient>(o, *tables.back()));
    }
    proxy.setFaults({.dropPerChunk = 0.01, .truncatePerChunk = 0.01, .stallPerChunk = 0.02, .stallMillis = 600});
    float t = 0.0f;
    for (int tick = 0; tick < 60; ++tick) {  // 6 s at 10 Hz, lights moving the whole time
        t += 0.05f;
        server.setLights(test::gridVpls(kLights, t));
        if (tick == 30) proxy.dropAll();  // and once, the whole network goes away
        std::this_thread::sleep_for(100ms);
    }
    proxy.setFaults({});
    const uint64_t v = server.version();
    const bool converged = test::waitFor(
        [&] {
            for (const auto& table : tables)
                if (table->version() != v) return false;
            return true;
        },
        30s);
    uint64_t connects = 0;
    for (const auto& c : clients) connects += c->stats().connects;
    std::printf("faults injected: %llu; connects: %llu for %d clients; server version %llu\n",
                static_cast<unsigned long long>(proxy.faultsInjected()), static_cast<unsigned long long>(connects), kClients,
                static_cast<unsigned long long>(v));
    ASSERT_TRUE(converged) << "every client reaches the server's version after the faults stop";
    EXPECT_GT(proxy.faultsInjected(), 5u);
    EXPECT_GT(connects, static_cast<uint64_t>(kClients)) << "the faults really broke connections";
    for (int i = 0; i < kClients; ++i) expectTableMatches(*tables[i], t, ("client " + std::to_string(i)).c_str());
}

TEST(Convergence, SlowLinkGetsFewerLargerUpdatesNotAQueue) {
    test::TestServer server(test::gridVpls(kLights, 0.0f));
    test::FaultProxy proxy(server.port(), 99);
    LightTable fastTable, slowTable;
    NetClientOptions o;
    o.port = server.port();
    NetClient fast(o, fastTable);
    ASSERT_TRUE(fast.waitForLights(10s));
    proxy.setThrottle(15000);  // 15 KB/s: a full update of 2000 moving lights is ~10 KB
    o.port = proxy.port();
    NetClient slow(o, slowTable);
    ASSERT_TRUE(slow.waitForLights(20s));
    float t = 0.0f;
    for (int tick = 0; tick < 40; ++tick) {  // 4 s at 10 Hz
        t += 0.05f;
        server.setLights(test::gridVpls(kLights, t));
        std::this_thread::sleep_for(100ms);
    }
    proxy.setThrottle(0);
    const uint64_t v = server.version();
    ASSERT_TRUE(test::waitFor([&] { return slowTable.version() == v && fastTable.version() == v; }, 20s));
    const auto fastUpdates = fast.stats().updatesApplied, slowUpdates = slow.stats().updatesApplied;
    std::printf("updates over 40 ticks: fast link %llu, 15 KB/s link %llu\n", static_cast<unsigned long long>(fastUpdates),
                static_cast<unsigned long long>(slowUpdates));
    EXPECT_LT(slowUpdates, fastUpdates) << "the slow link coalesces";
    expectTableMatches(slowTable, t, "slow client");
    expectTableMatches(fastTable, t, "fast client");
}

}  // namespace
}  // namespace lw
