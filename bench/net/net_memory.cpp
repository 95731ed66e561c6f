// net_memory: the server's memory per client (issue 4, "Benchmarks: Memory"), with the real
// lightwire-server binary read through its /metrics port:
//   1. resident memory with the solution alone, then with N clients (default 1000) connected and
//      holding the whole solution: the difference per client, against the goal of 32 KiB;
//   2. a slow client that falls behind while the lights move (the scene ticking): one that stops
//      reading, and one that reads a frame a second and acknowledges late. Resident memory and the
//      server's own per-client estimate are sampled over time: they must stay bounded (a slow client
//      gets fewer, larger updates, not a queue; one that stops reading is dropped with a reason).
// Usage: net_memory [--scene atrium] [--vpls 4096] [--clients 1000] [--seconds 15]
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <string>

#include "protocol/messages.h"
#include "tests/integration/process.h"
#include "bench/net/bench_flags.h"
#include "tests/net/load_clients.h"
#include "tests/net/net_test_util.h"

namespace {

using namespace lw;
using namespace std::chrono_literals;

struct Metrics {
    double resident = NAN, clientMemory = NAN, clients = NAN, lights = NAN, version = NAN, ticks = NAN;
};

Metrics metrics(uint16_t port) {
    const std::string r = test::httpGet(port, "/metrics");
    const auto at = r.find("\r\n\r\n");
    const std::string body = at == std::string::npos ? "" : r.substr(at + 4);
    return {test::prometheusValue(body, "lightwire_resident_bytes"), test::prometheusValue(body, "lightwire_client_memory_bytes"),
            test::prometheusValue(body, "lightwire_clients"), test::prometheusValue(body, "lightwire_lights"),
            test::prometheusValue(body, "lightwire_light_state_version"), test::prometheusValue(body, "lightwire_ticks_total")};
}

uint16_t readPortFile(const std::filesystem::path& file) {
    uint16_t port = 0;
    test::waitFor([&] { return std::ifstream(file) >> port && port != 0; }, 60s);
    return port;
}

struct Server {
    std::unique_ptr<test::ServerProcess> process;
    uint16_t metricsPort = 0;
};

Server start(const std::string& scene, uint32_t vpls, const std::string& tickHz, const std::string& name) {
    const auto dir = test::scratchDir(name);
    const auto portFile = dir / "metrics.port";
    std::filesystem::remove(portFile);
    Server s;
    s.process = std::make_unique<test::ServerProcess>(std::vector<std::string>{
        LW_SERVER_BIN, "--scene", scene, "--vpls", std::to_string(vpls), "--tick-hz", tickHz, "--max-clients", "5000", "--metrics-port", "0",
        "--metrics-port-file", portFile.string(), "--log-level", "warn"});
    s.metricsPort = readPortFile(portFile);
    return s;
}

double mib(double bytes) { return bytes / 1048576.0; }

int manyClients(const std::string& scene, uint32_t vpls, size_t count) {
    // Static lights (--tick-hz 0): every client converges on one version, so the memory is that of
    // sessions holding the whole solution, not of updates in flight.
    Server server = start(scene, vpls, "0", "many");
    if (!server.metricsPort) {
        std::fprintf(stderr, "net_memory: server did not start:\n%s\n", server.process->log().c_str());
        return 1;
    }
    std::this_thread::sleep_for(500ms);
    const Metrics idle = metrics(server.metricsPort);
    test::LoadClients clients(server.process->port(), count, protocol::kKnownCapabilities);
    const bool converged = test::waitFor(
        [&] { return clients.convergedTo(static_cast<uint64_t>(idle.version), static_cast<size_t>(idle.lights)) == count; }, 120s);
    std::this_thread::sleep_for(1s);  // the last writes complete and their buffers go back
    const Metrics busy = metrics(server.metricsPort);
    std::printf("\n%s, %u VPLs requested, %.0f lights: %zu clients %s (%llu failures)\n", scene.c_str(), vpls, idle.lights, count,
                converged ? "all converged" : "DID NOT all converge", static_cast<unsigned long long>(clients.failures()));
    std::printf("  server RSS with the solution alone   %8.1f MiB\n", mib(idle.resident));
    std::printf("  server RSS with %zu clients        %8.1f MiB\n", count, mib(busy.resident));
    std::printf("  per client on top of the solution    %8.1f KiB   (goal <= 32 KiB; the server's own estimate %.1f KiB)\n",
                (busy.resident - idle.resident) / static_cast<double>(count) / 1024.0, busy.clientMemory / 1024.0);
    clients.stop();
    return converged ? 0 : 1;
}

int slowClients(const std::string& scene, uint32_t vpls, int seconds) {
    // The scene's own animation at 30 Hz: every tick is a new version.
    Server server = start(scene, vpls, "30", "slow");
    if (!server.metricsPort) {
        std::fprintf(stderr, "net_memory: server did not start:\n%s\n", server.process->log().c_str());
        return 1;
    }
    std::this_thread::sleep_for(500ms);
    const Metrics before = metrics(server.metricsPort);
    // One that reads nothing after its Hello, with a small receive buffer so it backs up soon.
    test::RawPeer stalled(server.process->port(), 4096);
    stalled.sendMessage(test::testHello());
    // One that reads one frame a second and acknowledges what it read: it falls far behind the ticks.
    test::RawPeer lagging(server.process->port(), 4096);
    lagging.sendMessage(test::testHello());
    uint64_t laggingVersion = 0, laggingUpdates = 0;
    double firstResident = NAN, peakResident = before.resident, peakClient = 0.0;
    std::printf("\n%s ticking at 30 Hz: one client stops reading, one reads a frame a second\n", scene.c_str());
    std::printf("  %6s %8s %8s %8s %12s %18s\n", "t [s]", "ticks", "version", "clients", "RSS [MiB]", "est./client [KiB]");
    for (int t = 0; t <= seconds; ++t) {
        // The lagging client takes frames until it has one whole update, then acknowledges it and
        // sleeps out the second: one update a second while the server ticks 30 times.
        const auto second = std::chrono::steady_clock::now() + 1s;
        bool applied = false;
        while (!applied && std::chrono::steady_clock::now() < second) {
            const auto f = lagging.readFrame(std::chrono::duration_cast<std::chrono::milliseconds>(second - std::chrono::steady_clock::now()));
            if (!f) break;
            protocol::LightUpdate u;
            protocol::LightUpdatePart p;
            if (protocol::decode(*f, u)) laggingVersion = u.version, applied = true;
            else if (protocol::decode(*f, p) && p.part + 1 == p.partCount) laggingVersion = p.update.version, applied = true;
        }
        if (applied) {
            ++laggingUpdates;
            lagging.sendMessage(protocol::Ack{laggingVersion});
        }
        lagging.sendMessage(protocol::KeepAlive{});
        std::this_thread::sleep_until(second);
        stalled.sendMessage(protocol::KeepAlive{});  // alive, just not reading
        const Metrics m = metrics(server.metricsPort);
        if (t == 0) firstResident = m.resident;  // both connected, the stalled one already backed up
        peakResident = std::max(peakResident, m.resident);
        peakClient = std::max(peakClient, m.clientMemory);
        if (t % 3 == 0 || t == seconds)
            std::printf("  %6d %8.0f %8.0f %8.0f %12.1f %18.1f\n", t, m.ticks, m.version, m.clients, mib(m.resident), m.clientMemory / 1024.0);
    }
    bool closed = false;
    const protocol::ErrorCode code = stalled.readUntilClosed(15s, &closed);
    std::printf("  RSS before they connect %.1f MiB, at t = 0 %.1f MiB, peak over %d s %.1f MiB: growth while they fall behind %+.2f MiB; "
                "peak estimate per client %.1f KiB\n",
                mib(before.resident), mib(firstResident), seconds, mib(peakResident), mib(peakResident - firstResident), peakClient / 1024.0);
    std::printf("  the lagging client applied %llu updates (versions up to %llu of %.0f): coalesced, not queued\n",
                static_cast<unsigned long long>(laggingUpdates), static_cast<unsigned long long>(laggingVersion), metrics(server.metricsPort).version);
    std::printf("  the stalled client: %s%s\n", closed ? "dropped by the server" : "still connected",
                code == protocol::ErrorCode::None ? "" : (std::string(", error: ") + protocol::toString(code)).c_str());
    return 0;
}

}  // namespace

int main(int argc, char** argv) {
    std::setvbuf(stdout, nullptr, _IOLBF, 0);  // tables appear as they are measured
    std::string scene = "atrium";
    unsigned long long vpls = 4096, clients = 1000, seconds = 15;
    lw::bench::BenchFlags flags("net_memory",
                                "net_memory: the lightwire-server's resident memory per connected client, and with a stalled and\n"
                                "a lagging client while the lights move (read through its /metrics port).",
                                "usage: net_memory [--scene NAME] [--vpls N] [--clients C] [--seconds S]\n",
                                "  --scene NAME  a scene of the build's scenes folder (default atrium)\n"
                                "  --vpls N      VPLs the server solves for (default 4096)\n"
                                "  --clients C   clients for the per-client figure; 0 runs only the slow-client part (default 1000)\n"
                                "  --seconds S   how long the slow clients are watched (default 15)\n");
    flags.text("--scene", scene);
    flags.number("--vpls", vpls, 1, 1u << 24);
    flags.number("--clients", clients, 0, 100000);
    flags.number("--seconds", seconds, 1, 3600);
    if (const int rc = flags.parse(argc, argv); rc >= 0) return rc;
    const bool onlySlow = clients == 0;
    if (test::raiseDescriptorLimit() < clients + 64) {
        std::fprintf(stderr, "net_memory: the descriptor limit is too low for %llu clients\n", clients);
        return 1;
    }
    if (!onlySlow)
        if (int rc = manyClients(scene, vpls, clients)) return rc;
    return slowClients(scene, vpls, seconds);
}
