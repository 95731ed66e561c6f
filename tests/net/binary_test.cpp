// The real lightwire-server binary under load and through its /metrics port (issue 4): 1000
// concurrent clients on loopback all converge, and the server's resident memory stays bounded.
#include <fstream>

#include <gtest/gtest.h>

#include "protocol/messages.h"
#include "tests/integration/process.h"
#include "tests/net/load_clients.h"
#include "tests/net/net_test_util.h"

namespace lw {
namespace {

using namespace std::chrono_literals;

uint16_t readPortFile(const std::filesystem::path& file) {
    uint16_t port = 0;
    test::waitFor([&] { return std::ifstream(file) >> port && port != 0; }, 10s);
    return port;
}

TEST(ServerBinary, MetricsEndpointSpeaksPrometheusOverPlainHttp) {
    const auto dir = test::scratchDir("metrics");
    const auto portFile = dir / "metrics.port";
    std::filesystem::remove(portFile);
    test::ServerProcess server({LW_SERVER_BIN, "--scene", "cornell", "--vpls", "64", "--metrics-port", "0", "--metrics-port-file", portFile.string()});
    const uint16_t port = readPortFile(portFile);
    ASSERT_NE(port, 0) << server.log();
    test::LoadClients clients(server.port(), 3, protocol::kKnownCapabilities);
    ASSERT_TRUE(test::waitFor([&] { return clients.connected() == 3; }, 10s));
    std::this_thread::sleep_for(300ms);
    const std::string r = test::httpGet(port, "/metrics");
    ASSERT_EQ(r.rfind("HTTP/1.1 200 OK\r\n", 0), 0u) << r;
    EXPECT_NE(r.find("Content-Type: text/plain; version=0.0.4"), std::string::npos) << r;
    const std::string body = r.substr(r.find("\r\n\r\n") + 4);
    EXPECT_NE(body.find("# TYPE lightwire_clients gauge"), std::string::npos) << body;
    EXPECT_EQ(test::prometheusValue(body, "lightwire_clients"), 3.0) << body;
    EXPECT_GT(test::prometheusValue(body, "lightwire_bytes_sent_total"), 0.0);
    EXPECT_GE(test::prometheusValue(body, "lightwire_updates_sent_total"), 3.0);
    EXPECT_GT(test::prometheusValue(body, "lightwire_client_memory_bytes"), 0.0);
    EXPECT_GT(test::prometheusValue(body, "lightwire_resident_bytes"), 0.0);
    EXPECT_FALSE(std::isnan(test::prometheusValue(body, "lightwire_tick_seconds_total")));
    // Anything else is refused, and the endpoint survives garbage.
    EXPECT_EQ(test::httpGet(port, "/secret").rfind("HTTP/1.1 404", 0), 0u);
    {
        test::RawPeer junk(port);
        junk.sendBytes(std::vector<uint8_t>(9000, 'A'));  // a head over 8 KiB with no end
        junk.readUntilClosed(6s);
    }
    EXPECT_EQ(test::httpGet(port, "/metrics").rfind("HTTP/1.1 200", 0), 0u);
}

TEST(ServerBinary, ThousandConcurrentClientsConvergeWithBoundedMemory) {
    ASSERT_GE(test::raiseDescriptorLimit(), rlim_t{1100}) << "this test needs 1000 sockets (and the server as many)";
    const auto dir = test::scratchDir("load");
    const auto portFile = dir / "metrics.port";
    std::filesystem::remove(portFile);
    constexpr int kVpls = 1024;
    test::ServerProcess server({LW_SERVER_BIN, "--scene", "cornell", "--vpls", std::to_string(kVpls), "--metrics-port", "0",
                                "--metrics-port-file", portFile.string(), "--log-level", "warn"});
    const uint16_t metricsPort = readPortFile(portFile);
    ASSERT_NE(metricsPort, 0);
    const auto idle = test::httpGet(metricsPort, "/metrics");
    const std::string idleBody = idle.substr(idle.find("\r\n\r\n") + 4);
    const double rssIdle = test::prometheusValue(idleBody, "lightwire_resident_bytes");
    const double lights = test::prometheusValue(idleBody, "lightwire_lights");
    const double version = test::prometheusValue(idleBody, "lightwire_light_state_version");

    constexpr size_t kClients = 1000;
    test::LoadClients clients(server.port(), kClients, protocol::kKnownCapabilities);
    const bool converged = test::waitFor([&] { return clients.convergedTo(static_cast<uint64_t>(version), static_cast<size_t>(lights)) == kClients; }, 60s);
    const auto busy = test::httpGet(metricsPort, "/metrics");
    const std::string body = busy.substr(busy.find("\r\n\r\n") + 4);
    const double rssBusy = test::prometheusValue(body, "lightwire_resident_bytes");
    const double perClient = (rssBusy - rssIdle) / kClients;
    std::printf("1000 clients: %zu converged, %llu failures; server RSS %.1f MiB idle, %.1f MiB with clients: %.1f KiB per client "
                "(estimate from the sessions: %.1f KiB)\n",
                clients.convergedTo(static_cast<uint64_t>(version), static_cast<size_t>(lights)),
                static_cast<unsigned long long>(clients.failures()), rssIdle / 1048576.0, rssBusy / 1048576.0, perClient / 1024.0,
                test::prometheusValue(body, "lightwire_client_memory_bytes") / 1024.0);
    EXPECT_TRUE(converged);
    EXPECT_EQ(clients.failures(), 0u);
    EXPECT_EQ(test::prometheusValue(body, "lightwire_clients"), static_cast<double>(kClients));
    // The bound the design promises: a session is a socket, timers and small buffers; the update bytes
    // are shared. 64 KiB per client is twice the goal, so only a real per-client copy trips this.
    EXPECT_LT(perClient, 64.0 * 1024.0);
    clients.stop();
    EXPECT_EQ(server.stop(), 0) << server.log();
}

}  // namespace
}  // namespace lw
