// The server's session against broken and hostile peers (issue 4, "Faults and security"): each
// misbehaving connection is closed with an error code, and a well-behaved client beside it is served
// as if nothing happened. The real LightingServer/Session code runs in-process on synthetic lights.
#include <gtest/gtest.h>

#include "client/net/net_client.h"
#include "server/session.h"
#include "tests/net/net_test_util.h"

namespace lw {
namespace {

using namespace std::chrono_literals;
using test::RawPeer;
using test::TestServer;

SessionLimits fastLimits() {
    SessionLimits l;
    l.idleTimeout = 1500ms;
    l.stallTimeout = 1500ms;
    l.keepAlive = 250ms;
    l.handshakeTimeout = 1000ms;
    l.maxFramesPerSecond = 50;
    l.frameBurst = 100;
    return l;
}

// A well-behaved client that must converge whatever happened to the others.
void expectHealthyClientConverges(TestServer& server) {
    LightTable table;
    NetClientOptions o;
    o.port = server.port();
    NetClient client(o, table);
    ASSERT_TRUE(client.waitForLights(10s)) << client.lastError();
    const uint64_t v = server.version();
    EXPECT_TRUE(test::waitFor([&] { return table.version() == v; }, 10s));
    EXPECT_EQ(table.size(), server.call([&] { return server.state().size(); }));
}

// The server counts a write's bytes in its completion handler, which may run after the client has
// already read them: a baseline taken right after waitForLights can miss the snapshot. This waits
// until the count is non-zero and has stopped moving.
uint64_t settledLightBytesSent(TestServer& server) {
    uint64_t last = server.totals().lightBytesSent;
    const auto deadline = std::chrono::steady_clock::now() + 5s;
    for (int stable = 0; stable < 3 && std::chrono::steady_clock::now() < deadline;) {
        std::this_thread::sleep_for(50ms);
        const uint64_t now = server.totals().lightBytesSent;
        stable = (now == last && now > 0) ? stable + 1 : 0;
        last = now;
    }
    return last;
}

TEST(SessionFaults, ConstantTimeEqualIsEqualityForEveryLengthAndPosition) {
    EXPECT_TRUE(constantTimeEqual("", ""));
    EXPECT_TRUE(constantTimeEqual("s3cret", "s3cret"));
    EXPECT_FALSE(constantTimeEqual("s3cret", ""));
    EXPECT_FALSE(constantTimeEqual("", "s3cret"));
    EXPECT_FALSE(constantTimeEqual("s3cret", "s3cre"));   // prefix
    EXPECT_FALSE(constantTimeEqual("s3cret", std::string("s3cret\0", 7)));  // a trailing NUL is not padding
    const std::string token(256, 'k');
    for (size_t i = 0; i < token.size(); i += 17) {
        std::string wrong = token;
        wrong[i] ^= 1;
        EXPECT_FALSE(constantTimeEqual(token, wrong)) << "differs at byte " << i;
    }
}

TEST(SessionFaults, AuthTokenIsRequiredAndChecked) {
    SessionLimits limits = fastLimits();
    limits.authToken = "s3cret";
    TestServer server(test::gridVpls(64), limits);
    for (const std::string token : {"", "s3cre", "s3cret!", "S3cret"}) {
        RawPeer peer(server.port());
        protocol::Hello h = test::testHello();
        h.authToken = token;
        ASSERT_TRUE(peer.sendMessage(h));
        EXPECT_EQ(peer.readUntilClosed(5s), protocol::ErrorCode::Unauthorized) << "token '" << token << "'";
    }
    RawPeer peer(server.port());
    protocol::Hello h = test::testHello();
    h.authToken = "s3cret";
    ASSERT_TRUE(peer.sendMessage(h));
    const auto f = peer.readFrame(5s);
    ASSERT_TRUE(f);
    EXPECT_EQ(f->type, protocol::MessageType::Welcome);
}

TEST(SessionFaults, MalformedTruncatedOversizedAndUnnegotiatedFramesCloseThatConnectionOnly) {
    TestServer server(test::gridVpls(256), fastLimits());
    RawPeer bystander(server.port());
    ASSERT_TRUE(bystander.sendMessage(test::testHello()));

    struct Case {
        const char* what;
        std::vector<uint8_t> bytes;
        protocol::ErrorCode expected;
    };
    std::vector<Case> cases;
    // A header announcing 1 MiB: far over what a client may send (4 KiB), refused before any body.
    cases.push_back({"oversized", {0x00, 0x00, 0x10, 0x00, static_cast<uint8_t>(protocol::MessageType::Hello)}, protocol::ErrorCode::FrameTooLarge});
    // The zstd flag without having negotiated it (the server never accepts compressed client frames).
    cases.push_back({"zstd flag", {0x01, 0, 0, 0, static_cast<uint8_t>(protocol::kFrameFlagZstd | 1), 0x00}, protocol::ErrorCode::MalformedFrame});
    cases.push_back({"unknown type", {0x00, 0, 0, 0, 0x55}, protocol::ErrorCode::MalformedFrame});
    {
        auto hello = protocol::encodeFrame(test::testHello());
        hello.push_back(0xff);  // trailing garbage inside the frame
        hello[0] += 1;
        cases.push_back({"hello with trailing garbage", hello, protocol::ErrorCode::MalformedFrame});
    }
    {
        auto bytes = protocol::encodeFrame(test::testHello());
        auto ack = protocol::encodeFrame(protocol::Ack{12345});
        bytes.insert(bytes.end(), ack.begin(), ack.end());
        cases.push_back({"ack never sent", bytes, protocol::ErrorCode::MalformedFrame});
    }
    {
        protocol::Hello h = test::testHello();
        h.version = protocol::kProtocolVersion + 1;
        cases.push_back({"version", protocol::encodeFrame(h), protocol::ErrorCode::VersionMismatch});
        h = test::testHello();
        h.magic = 0x12345678;
        cases.push_back({"magic", protocol::encodeFrame(h), protocol::ErrorCode::BadMagic});
    }
    cases.push_back({"keep-alive before hello", protocol::encodeFrame(protocol::KeepAlive{1}), protocol::ErrorCode::MalformedFrame});
    for (const auto& c : cases) {
        RawPeer peer(server.port());
        ASSERT_TRUE(peer.sendBytes(c.bytes)) << c.what;
        bool closed = false;
        EXPECT_EQ(peer.readUntilClosed(5s, &closed), c.expected) << c.what;
        EXPECT_TRUE(closed) << c.what;
    }
    // Truncated frames and abrupt disconnects: 3 bytes of a header, half a Hello, then gone.
    for (size_t cut : {size_t{3}, size_t{9}}) {
        RawPeer peer(server.port());
        auto hello = protocol::encodeFrame(test::testHello());
        hello.resize(cut);
        ASSERT_TRUE(peer.sendBytes(hello));
    }
    // A peer that connects and never speaks is closed after the handshake timeout.
    {
        RawPeer silent(server.port());
        bool closed = false;
        EXPECT_EQ(silent.readUntilClosed(5s, &closed), protocol::ErrorCode::Timeout);
        EXPECT_TRUE(closed);
    }
    const auto welcome = bystander.readFrame(5s);
    ASSERT_TRUE(welcome);
    EXPECT_EQ(welcome->type, protocol::MessageType::Welcome);
    expectHealthyClientConverges(server);
}

TEST(SessionFaults, HalfOpenClientIsDroppedAfterTheIdleTimeout) {
    TestServer server(test::gridVpls(64), fastLimits());
    RawPeer peer(server.port());
    ASSERT_TRUE(peer.sendMessage(test::testHello()));
    // It reads what comes but never sends another byte: no Ack, no keep-alive, as a peer whose host
    // vanished would (from the server's side, the socket stays open).
    bool closed = false;
    EXPECT_EQ(peer.readUntilClosed(8s, &closed), protocol::ErrorCode::Timeout);
    EXPECT_TRUE(closed);
    EXPECT_TRUE(test::waitFor([&] { return server.clients() == 0; }, 2s));
    EXPECT_EQ(server.totals().clientsDropped, 1u);
}

TEST(SessionFaults, ClientThatKeepsSendingKeepAlivesStays) {
    TestServer server(test::gridVpls(64), fastLimits());
    RawPeer peer(server.port());
    ASSERT_TRUE(peer.sendMessage(test::testHello()));
    for (int i = 0; i < 12; ++i) {  // 3 s, twice the idle timeout
        ASSERT_TRUE(peer.sendMessage(protocol::KeepAlive{0}));
        std::this_thread::sleep_for(250ms);
    }
    EXPECT_EQ(server.clients(), 1u);
}

TEST(SessionFaults, FloodingClientIsRateLimited) {
    TestServer server(test::gridVpls(64), fastLimits());
    RawPeer peer(server.port());
    std::vector<uint8_t> flood = protocol::encodeFrame(test::testHello());
    const auto ka = protocol::encodeFrame(protocol::KeepAlive{0});
    for (int i = 0; i < 2000; ++i) flood.insert(flood.end(), ka.begin(), ka.end());
    peer.sendBytes(flood);  // may fail part-way once the server closes
    bool closed = false;
    EXPECT_EQ(peer.readUntilClosed(5s, &closed), protocol::ErrorCode::RateLimited);
    EXPECT_TRUE(closed);
    expectHealthyClientConverges(server);
}

TEST(SessionFaults, ClientThatStopsReadingIsDroppedWithBoundedMemory) {
    // 200k lights: a ~3.5 MB snapshot, more than a 64 KiB send buffer and a 4 KiB receive buffer hold,
    // so for a peer that reads nothing the server's write stalls.
    SessionLimits limits = fastLimits();
    limits.socketSendBufferBytes = 64 << 10;
    TestServer server(test::gridVpls(200000), limits);
    RawPeer stuck(server.port(), 4096);
    ASSERT_TRUE(stuck.sendMessage(test::testHello(protocol::kCapabilityMultipart)));  // uncompressed: the bytes stay big
    // It keeps proving it is alive, so only the stall can end it.
    const auto end = std::chrono::steady_clock::now() + 8s;
    bool dropped = false;
    for (int i = 1; std::chrono::steady_clock::now() < end && !dropped; ++i) {
        stuck.sendMessage(protocol::KeepAlive{0});
        // Meanwhile the lights keep changing: the stuck client must not accumulate updates.
        server.setLights(test::gridVpls(200000, 0.1f * static_cast<float>(i)));
        std::this_thread::sleep_for(200ms);
        dropped = server.totals().clientsDropped == 1;
    }
    EXPECT_TRUE(dropped) << "a client that reads nothing must be dropped as too slow";
    EXPECT_EQ(server.totals().updatesSent, 1u) << "updates coalesce while one is in flight; none queue up";
    EXPECT_TRUE(test::waitFor([&] { return server.clients() == 0; }, 2s));
}

TEST(SessionFaults, BurstOfConnectionsThenAbruptDisconnects) {
    TestServer server(test::gridVpls(512), fastLimits(), 150);
    std::vector<std::unique_ptr<RawPeer>> peers;
    for (int i = 0; i < 200; ++i) {
        peers.push_back(std::make_unique<RawPeer>(server.port()));
        if (i % 2 == 0) peers.back()->sendMessage(test::testHello());
    }
    // Over the limit of 150: the rest are told so.
    int full = 0;
    for (auto& p : peers) {
        if (auto f = p->readFrame(200ms); f && f->type == protocol::MessageType::Error) {
            protocol::ErrorMessage m;
            if (protocol::decode(*f, m) && m.code == protocol::ErrorCode::TooManyClients) ++full;
        }
    }
    EXPECT_GE(full, 50 - 1);
    peers.clear();  // every one vanishes at once, some mid-snapshot
    EXPECT_TRUE(test::waitFor([&] { return server.clients() == 0; }, 10s));
    expectHealthyClientConverges(server);
}

TEST(SessionFaults, StaticSceneCostsOnlyKeepAlivesAfterTheSnapshot) {
    SessionLimits limits = fastLimits();
    TestServer server(test::gridVpls(1024), limits);
    LightTable table;
    NetClientOptions o;
    o.port = server.port();
    NetClient client(o, table);
    ASSERT_TRUE(client.waitForLights(10s));
    const uint64_t afterSnapshot = settledLightBytesSent(server);
    const uint64_t bytesAfterSnapshot = server.totals().bytesSent;
    // The solver re-solves and finds the same lights (to within quantisation): nothing to send.
    for (int i = 0; i < 10; ++i) {
        server.setLights(test::gridVpls(1024));
        std::this_thread::sleep_for(100ms);
    }
    std::this_thread::sleep_for(500ms);
    const ServerTotals t = server.totals();
    EXPECT_EQ(t.lightBytesSent - afterSnapshot, 0u) << "bytes of light data after the snapshot";
    EXPECT_GT(t.bytesSent, bytesAfterSnapshot) << "keep-alives still flow";
    EXPECT_EQ(t.updatesSent, 1u);
}

TEST(SessionFaults, BandwidthBudgetPacesUpdates) {
    TestServer server(test::gridVpls(2000), fastLimits());
    LightTable table;
    NetClientOptions o;
    o.port = server.port();
    o.bandwidthBytesPerSecond = 20000;  // a ~35 KB snapshot, then ~2 KB updates: a few per second at most
    NetClient client(o, table);
    ASSERT_TRUE(client.waitForLights(10s));
    const uint64_t bytes0 = settledLightBytesSent(server);
    const auto t0 = std::chrono::steady_clock::now();
    for (int i = 1; i <= 30; ++i) {  // 3 s of lights moving at 10 Hz
        server.setLights(test::gridVpls(2000, 0.05f * static_cast<float>(i)));
        std::this_thread::sleep_for(100ms);
    }
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const double rate = static_cast<double>(server.totals().lightBytesSent - bytes0) / seconds;
    std::printf("paced: %.0f bytes/s of light data against a budget of 20000 (%llu updates)\n", rate,
                static_cast<unsigned long long>(server.totals().updatesSent));
    // The pacing rule is: the next update waits until the last one's bytes fit the budget, so the
    // long-run rate cannot exceed it by more than one update over the whole window.
    EXPECT_LE(rate, 20000.0 * 1.0 + 40000.0 / seconds);
    // ...and the client still converges, on fewer, larger updates.
    const uint64_t v = server.version();
    EXPECT_TRUE(test::waitFor([&] { return table.version() == v; }, 10s));
}

TEST(SessionFaults, HugeSnapshotIsSplitIntoPartsAndAppliedAtomically) {
    // 1M lights: a ~17 MB snapshot, four times kMaxFrameBytes.
    constexpr size_t kLights = 1u << 20;
    TestServer server(test::gridVpls(kLights), fastLimits());
    LightTable table;
    NetClientOptions o;
    o.port = server.port();
    NetClient client(o, table);
    ASSERT_TRUE(client.waitForLights(60s)) << client.lastError();
    // The first thing the renderer can ever see is the whole snapshot, never a part of it.
    EXPECT_EQ(table.size(), kLights);
    EXPECT_EQ(client.stats().updatesApplied, 1u);
    const auto lights = table.lights();
    const auto maxError = protocol::positionMaxError(test::kTestBounds);
    for (size_t i = 0; i < lights.size(); i += 997) {
        const Light want = test::gridVpl(static_cast<uint32_t>(i));
        ASSERT_EQ(lights[i].id, want.id);
        for (int a = 0; a < 3; ++a) ASSERT_NEAR(lights[i].position[a], want.position[a], maxError[a]);
    }
    // Counted as each write completes, which may trail the client's read (settledLightBytesSent).
    EXPECT_TRUE(test::waitFor([&] { return server.totals().lightBytesSent > size_t{protocol::kMaxFrameBytes}; }, 2s));

    // A client that cannot take parts is told why, not sent a frame it would reject.
    LightTable oldTable;
    o.capabilities = 0;
    o.reconnect = false;
    NetClient old(o, oldTable);
    EXPECT_FALSE(old.waitForLights(20s));
    EXPECT_NE(old.lastError().find("parts"), std::string::npos) << old.lastError();
}

}  // namespace
}  // namespace lw
