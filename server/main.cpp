// lightwire-server: loads a scene, computes its indirect light as VPLs with Embree, and streams the
// lights to any number of clients as delta updates over TCP (thesis §4.2).
#include <sys/resource.h>
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <cstdio>
#include <fstream>
#include <stdexcept>

#include <CLI/CLI.hpp>
#include <asio.hpp>
#include <fmt/format.h>

#include "protocol/messages.h"
#include "server/daemon.h"
#include "server/light_state.h"
#include "server/lighting_server.h"
#include "server/lighting_solver.h"
#include "server/metrics_server.h"
#include "shared/log.h"
#include "shared/scene.h"
#include "shared/scene_path.h"

namespace {

struct Options {
    std::string scene = "cornell";
    std::string bind = "127.0.0.1";
    int port = 7447;  // checked to 0..65535 by its flag
    uint32_t vpls = 1024;
    uint32_t bounces = 1;
    float rangeThreshold = 0.05f;
    double tickHz = 30.0;
    uint32_t maxClients = 1024;
    std::string authToken;
    bool daemon = false;
    std::string pidFile;
    std::string logFile = "lightwire-server.log";
    std::string portFile;
    std::string logLevel = "info";
    int metricsPort = -1;  // -1: no /metrics; 0: the OS picks a port
    std::string metricsPortFile;
    double idleTimeoutSeconds = 10.0;
    double maxClientFramesPerSecond = 200.0;
    double stallTimeoutSeconds = 10.0;
};

// Each client is a socket: 1000 clients need more than the usual soft limit of 1024 descriptors.
void raiseDescriptorLimit() {
    rlimit limit{};
    if (getrlimit(RLIMIT_NOFILE, &limit) == 0 && limit.rlim_cur < limit.rlim_max) {
        limit.rlim_cur = limit.rlim_max;
        if (setrlimit(RLIMIT_NOFILE, &limit) != 0) lw::log::warn("cannot raise the descriptor limit to {}", limit.rlim_max);
    }
}

// The port files are how scripts find a server started with port 0: one that cannot be written is an
// error that names the flag and the file, not a server nobody can reach.
void writePortFile(const char* flag, const std::string& path, unsigned port) {
    std::ofstream file(path);
    file << port << "\n";
    if (!file.flush()) throw std::runtime_error(fmt::format("{} {}: cannot write it", flag, path));
}

long residentKiB() {
    std::ifstream status("/proc/self/status");
    std::string line;
    while (std::getline(status, line))
        if (line.rfind("VmRSS:", 0) == 0) return std::strtol(line.c_str() + 6, nullptr, 10);
    return -1;
}


int run(const Options& opt, lw::Daemon& daemon) {
    using namespace lw;
    const Scene scene = loadScene(resolveScenePath(opt.scene));
    log::info("scene {}: {} triangles, {} materials, {} primary lights", scene.sourcePath.string(), scene.triangleCount(),
              scene.materials.size(), scene.lights.size());

    VplSettings settings;
    settings.vplCount = opt.vpls;
    settings.bounces = opt.bounces;
    settings.rangeThreshold = opt.rangeThreshold;
    LightingSolver solver(scene, settings);
    log::info("embree BVH built in {:.1f} ms", solver.embree().buildMilliseconds());

    LightState state(protocol::QuantizationContext{quantizationBoundsFor(scene)});
    const auto clock0 = std::chrono::steady_clock::now();
    TickStats first;
    state.replace(solver.update(0.0, first));
    log::info("instant radiosity: {} VPLs from {} lights ({} bounce{}), {} rays in {:.1f} ms", first.vplCount, first.lightsResolved,
              settings.bounces, settings.bounces == 1 ? "" : "s", first.vpl.raysTraced, first.vpl.milliseconds);

    protocol::Welcome welcome;
    welcome.version = protocol::kProtocolVersion;
    welcome.sceneBounds = state.quantization().sceneBounds;
    welcome.sceneHash = scene.contentHash;
    welcome.tickHz = static_cast<uint32_t>(opt.tickHz);
    welcome.serverName = "lightwire-server";

    asio::io_context io(1);
    raiseDescriptorLimit();
    SessionLimits limits;
    limits.authToken = opt.authToken;
    const auto ms = [](double seconds) { return std::chrono::milliseconds(static_cast<int64_t>(seconds * 1000.0)); };
    limits.idleTimeout = ms(opt.idleTimeoutSeconds);
    limits.stallTimeout = ms(opt.stallTimeoutSeconds);
    // An honest client sends one Ack per update plus a keep-alive per second: leave room above the tick rate.
    limits.maxFramesPerSecond = std::max(opt.maxClientFramesPerSecond, 4.0 * opt.tickHz + 10.0);
    limits.frameBurst = 2.0 * limits.maxFramesPerSecond;
    LightingServer server(io, ListenOptions{opt.bind, static_cast<uint16_t>(opt.port), opt.maxClients}, limits, state, welcome);
    const std::string where = fmt::format("{}:{}", opt.bind, server.port());
    log::info("listening on {}", where);
    if (!opt.portFile.empty()) writePortFile("--port-file", opt.portFile, server.port());
    daemon.ready(fmt::format("lightwire-server listening on {} (pid {})", where, getpid()));
    std::printf("lightwire-server listening on %s\n", where.c_str());
    std::fflush(stdout);

    // Tick statistics for /metrics (written and read on the io thread).
    struct TickTotals {
        uint64_t ticks = 0;
        double seconds = 0.0;
        double lastSeconds = 0.0;
    } ticks;
    std::unique_ptr<MetricsServer> metrics;
    if (opt.metricsPort >= 0) {
        metrics = std::make_unique<MetricsServer>(io, "127.0.0.1", static_cast<uint16_t>(opt.metricsPort), [&] {
            const ServerTotals t = server.totals();
            const double clients = static_cast<double>(server.clientCount());
            std::string out;
            out += prometheusMetric("lightwire_clients", "gauge", "Clients connected now.", clients);
            out += prometheusMetric("lightwire_clients_accepted_total", "counter", "Clients accepted since start.", static_cast<double>(t.clientsAccepted));
            out += prometheusMetric("lightwire_clients_rejected_total", "counter", "Clients refused (server full).", static_cast<double>(t.clientsRejected));
            out += prometheusMetric("lightwire_clients_dropped_total", "counter", "Sessions ended by an error or a limit.", static_cast<double>(t.clientsDropped));
            out += prometheusMetric("lightwire_bytes_sent_total", "counter", "Bytes written to clients.", static_cast<double>(t.bytesSent));
            out += prometheusMetric("lightwire_light_bytes_sent_total", "counter", "Bytes of light update frames written to clients.", static_cast<double>(t.lightBytesSent));
            out += prometheusMetric("lightwire_bytes_received_total", "counter", "Bytes read from clients.", static_cast<double>(t.bytesReceived));
            out += prometheusMetric("lightwire_updates_sent_total", "counter", "Light updates sent to clients.", static_cast<double>(t.updatesSent));
            out += prometheusMetric("lightwire_lights", "gauge", "Lights in the shared solution.", static_cast<double>(state.size()));
            out += prometheusMetric("lightwire_light_state_version", "gauge", "Version of the shared solution.", static_cast<double>(state.version()));
            out += prometheusMetric("lightwire_ticks_total", "counter", "Animation ticks solved.", static_cast<double>(ticks.ticks));
            out += prometheusMetric("lightwire_tick_seconds_total", "counter", "Time spent in ticks (solve and notify).", ticks.seconds);
            out += prometheusMetric("lightwire_tick_seconds_last", "gauge", "Duration of the last tick.", ticks.lastSeconds);
            out += prometheusMetric("lightwire_shared_state_bytes", "gauge", "Estimated bytes of the shared light solution and its update cache.",
                                    static_cast<double>(state.memoryEstimateBytes()));
            out += prometheusMetric("lightwire_client_memory_bytes", "gauge", "Estimated bytes per client on top of the shared solution (mean).",
                                    clients > 0 ? static_cast<double>(server.sessionMemoryBytes()) / clients : 0.0);
            out += prometheusMetric("lightwire_resident_bytes", "gauge", "Resident memory of the server process.", 1024.0 * static_cast<double>(residentKiB()));
            return out;
        });
        log::info("metrics on http://127.0.0.1:{}/metrics", metrics->port());
        if (!opt.metricsPortFile.empty()) writePortFile("--metrics-port-file", opt.metricsPortFile, metrics->port());
    }

    asio::signal_set signals(io, SIGINT, SIGTERM);
    signals.async_wait([&](const asio::error_code& ec, int signo) {
        if (ec) return;
        log::info("signal {}: shutting down", signo);
        server.stop();
        if (metrics) metrics->stop();
        // Give sessions a moment to flush their shutdown frames, then end the loop.
        auto t = std::make_shared<asio::steady_timer>(io, std::chrono::milliseconds(100));
        t->async_wait([&io, t](const asio::error_code&) { io.stop(); });
    });

    // Animated lights: a tick timer re-solves what moved and wakes the sessions that are ready.
    asio::steady_timer tick(io);
    std::function<void()> armTick;
    struct TickWindow {
        double start = 0.0;
        uint64_t ticks = 0;
        double seconds = 0.0, solveMs = 0.0, maxSeconds = 0.0;
        uint64_t lightsResolved = 0;
    } window;
    if (solver.dynamic() && opt.tickHz > 0.0) {
        const auto period = std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(1.0 / opt.tickHz));
        armTick = [&, period] {
            tick.expires_after(period);
            tick.async_wait([&](const asio::error_code& ec) {
                if (ec) return;
                const double t = std::chrono::duration<double>(std::chrono::steady_clock::now() - clock0).count();
                TickStats stats;
                const auto t0 = std::chrono::steady_clock::now();
                if (state.replace(solver.update(t, stats))) server.lightsChanged();
                state.pruneRemovedBefore(server.oldestAckedVersion());
                ticks.lastSeconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
                ticks.seconds += ticks.lastSeconds;
                ticks.ticks++;
                log::debug("tick t={:.2f}s: {} lights re-solved, {:.2f} ms", t, stats.lightsResolved, stats.vpl.milliseconds);
                // The per-tick cost, printed every 10 s (and exported on /metrics as lightwire_tick_seconds_*).
                window.ticks++;
                window.seconds += ticks.lastSeconds;
                window.solveMs += stats.vpl.milliseconds;
                window.maxSeconds = std::max(window.maxSeconds, ticks.lastSeconds);
                window.lightsResolved += stats.lightsResolved;
                if (t - window.start >= 10.0) {
                    log::info("ticks: {} in {:.1f} s, {:.2f} ms mean ({:.2f} ms VPL solve), {:.2f} ms max, {:.1f} lights re-solved per tick",
                              window.ticks, t - window.start, 1e3 * window.seconds / window.ticks, window.solveMs / window.ticks,
                              1e3 * window.maxSeconds, double(window.lightsResolved) / window.ticks);
                    window = TickWindow{t};
                }
                armTick();
            });
        };
        armTick();
        log::info("{} animated lights: ticking at {} Hz", scene.lights.size(), opt.tickHz);
    } else {
        log::info("static lighting: solved once, clients get one snapshot and keep-alives");
    }

    io.run();
    const ServerTotals totals = server.totals();
    log::info("stopped: {} clients served, {} rejected, {} dropped, {} bytes sent ({} of light updates) in {} updates", totals.clientsAccepted,
              totals.clientsRejected, totals.clientsDropped, totals.bytesSent, totals.lightBytesSent, totals.updatesSent);
    return 0;
}

}  // namespace

int main(int argc, char** argv) {
    lw::log::setTag("lightwire-server");
    Options opt;
    CLI::App app{"lightwire-server: computes indirect light as virtual point lights and streams it to lightwire clients"};
    app.add_option("--scene", opt.scene, "glTF file, or the name of a built-in scene (cornell, atrium)")->capture_default_str();
    app.add_option("--bind", opt.bind, "address to listen on")->capture_default_str();
    app.add_option("--port", opt.port, "TCP port; 0 picks a free one and prints it")->capture_default_str()->check(CLI::Range(0, 65535));
    app.add_option("--vpls", opt.vpls, "VPL budget over all lights (0: direct light only)")->capture_default_str()->check(CLI::Range(0u, 1u << 22));
    app.add_option("--bounces", opt.bounces, "indirect bounces per light path")->capture_default_str()->check(CLI::Range(1u, 8u));
    app.add_option("--vpl-range-threshold", opt.rangeThreshold, "VPL range cut, as a fraction of a VPL's share of the mean indirect irradiance")
        ->capture_default_str()
        ->check(CLI::Range(1e-6f, 10.0f));
    app.add_option("--tick-hz", opt.tickHz, "light animation ticks per second")->capture_default_str()->check(CLI::Range(0.0, 1000.0));
    app.add_option("--max-clients", opt.maxClients, "clients served at once; more are refused")->capture_default_str()->check(CLI::Range(1u, 100000u));
    app.add_option("--auth-token", opt.authToken, "require clients to present this token");
    app.add_flag("--daemon", opt.daemon, "detach and run in the background once listening");
    app.add_option("--pid-file", opt.pidFile, "with --daemon: write the daemon's pid here");
    app.add_option("--log-file", opt.logFile, "with --daemon: where the log goes")->capture_default_str();
    app.add_option("--port-file", opt.portFile, "write the port listened on to this file");
    app.add_option("--log-level", opt.logLevel, "debug, info, warn, error or off")->capture_default_str();
    app.add_option("--metrics-port", opt.metricsPort, "serve Prometheus /metrics on 127.0.0.1 at this port (0: any free one; default: off)")
        ->check(CLI::Range(0, 65535));
    app.add_option("--metrics-port-file", opt.metricsPortFile, "write the /metrics port to this file");
    app.add_option("--idle-timeout", opt.idleTimeoutSeconds, "drop a client that sends nothing for this many seconds (clients send a keep-alive each second)")
        ->capture_default_str()
        ->check(CLI::Range(1.0, 3600.0));
    app.add_option("--stall-timeout", opt.stallTimeoutSeconds, "drop a client that reads nothing for this many seconds while data waits for it")
        ->capture_default_str()
        ->check(CLI::Range(1.0, 3600.0));
    app.add_option("--max-client-rate", opt.maxClientFramesPerSecond, "frames per second a client may send (burst: twice that); more is RateLimited")
        ->capture_default_str()
        ->check(CLI::Range(1.0, 1e6));
    try {
        app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        return app.exit(e);
    }
    lw::log::Level level;
    if (!lw::log::parseLevel(opt.logLevel, level)) {
        std::fprintf(stderr, "lightwire-server: --log-level %s: expected debug, info, warn, error or off\n", opt.logLevel.c_str());
        return 2;
    }
    lw::log::setLevel(level);

    lw::Daemon daemon;
    if (opt.daemon) {
        // Fail in the foreground on the cheap checks, then detach before Embree starts its threads.
        try {
            lw::resolveScenePath(opt.scene);
        } catch (const lw::SceneError& e) {
            std::fprintf(stderr, "lightwire-server: %s\n", e.what());
            return 2;
        }
        daemon = lw::Daemon::detach(opt.logFile, opt.pidFile);
    }
    try {
        return run(opt, daemon);
    } catch (const lw::SceneError& e) {
        lw::log::error("{}", e.what());
        daemon.failed(e.what());
        return 2;
    } catch (const std::exception& e) {
        lw::log::error("{}", e.what());
        daemon.failed(e.what());
        return 1;
    }
}
