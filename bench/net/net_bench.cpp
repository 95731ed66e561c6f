// net_bench: what light updates cost on the wire and on the server (issue 4, "Benchmarks").
//   1. Bytes per changed VPL and bytes/s per client at 10 updates/s, for a static scene, one moving
//      light (the atrium's orbiting 'wisp') and every light moving (each primary light given a small
//      orbit), in the base encoding, with FieldPositionDelta, with zstd, and in the compact layout
//      (kCapabilityFieldDeltas), against a naive float32 record per changed light; and where the bits
//      of a changed light go.
//   2. Server CPU per client per update with N lightweight clients on loopback at 10 Hz, and from it
//      the clients one core serves (the shared solve is excluded: it is paid once, not per client).
// Usage: net_bench [--vpls 4096] [--ticks 30] [--clients 1000] [--scene atrium]
#include <time.h>

#include <chrono>
#include <cstdio>
#include <algorithm>
#include <bit>
#include <cstdlib>
#include <cstring>
#include <string>

#include "protocol/frame.h"
#include "server/light_state.h"
#include "server/lighting_solver.h"
#include "shared/log.h"
#include "shared/scene.h"
#include "bench/net/bench_flags.h"
#include "tests/net/load_clients.h"
#include "tests/net/net_test_util.h"

namespace {

using namespace lw;

// Naive float32 encoding of one changed light: id, position, direction, intensity (3 floats each),
// range: 4 + 36 + 4 = 44 bytes; plus the same frame and version header as ours, per update.
constexpr size_t kNaiveBytesPerLight = 44;

double threadCpuSeconds() {
    timespec ts{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}


std::vector<std::vector<Light>> solveTicks(const Scene& scene, uint32_t vpls, int ticks, double hz) {
    VplSettings settings;
    settings.vplCount = vpls;
    LightingSolver solver(scene, settings);
    std::vector<std::vector<Light>> out;
    for (int i = 0; i <= ticks; ++i) {
        TickStats stats;
        out.push_back(solver.update(static_cast<double>(i) / hz, stats));
    }
    return out;
}

struct WireStats {
    size_t updates = 0, changed = 0, bytes = 0, naive = 0;
};

WireStats measureWire(const std::vector<std::vector<Light>>& ticks, const protocol::Bounds& bounds, UpdateEncoding enc) {
    LightState state(protocol::QuantizationContext{bounds});
    state.replace(ticks[0]);
    WireStats s;
    uint64_t acked = state.version();
    for (size_t i = 1; i < ticks.size(); ++i) {
        if (!state.replace(ticks[i])) continue;  // nothing changed: no update, only keep-alives
        const auto encoded = state.encodedChangesSince(acked, enc);
        s.updates++;
        s.changed += encoded->deltaCount;
        s.bytes += encoded->bytes;
        s.naive += protocol::kFrameHeaderBytes + 8 + encoded->deltaCount * kNaiveBytesPerLight;
        acked = state.version();
    }
    return s;
}

// Where the bits of a changed light go for clients that take everything (position deltas and the
// compact layout): the average bits of each part of a delta, and the share of deltas with each field,
// so the per-VPL figure can be read. The parts are counted as messages.h lays them out.
void breakdownTable(const std::vector<std::vector<Light>>& ticks, const protocol::Bounds& bounds) {
    using namespace protocol;
    LightState state(QuantizationContext{bounds});
    state.replace(ticks[0]);
    uint64_t acked = state.version();
    size_t deltas = 0, updates = 0;
    double idBits = 0, shapeBits = 0, posBits = 0, dirBits = 0, intensityBits = 0, rangeBits = 0, restBits = 0, frameBits = 0;
    size_t withField[8] = {}, asCodeChange[8] = {};
    for (size_t i = 1; i < ticks.size(); ++i) {
        if (!state.replace(ticks[i])) continue;
        const LightUpdate u = state.changesSince(acked, true, true);
        acked = state.version();
        ++updates;
        const double total = static_cast<double>(measureBits(u, state.quantization()));
        frameBits += 8.0 * kFrameHeaderBytes;
        double counted = 0;
        uint32_t previous = 0;
        std::vector<uint16_t> shapes;  // the compact layout's two most recent shapes (mask, code changes)
        std::vector<PositionCodeDelta> recent;  // the compact layout's two most recent moves
        for (size_t k = 0; k < u.deltas.size(); ++k) {
            const auto& d = u.deltas[k];
            const uint64_t gap = k == 0 ? 0 : d.id - previous - 2;
            const double id = k == 0 ? varintBits(d.id) : d.id == previous + 1 ? 1 : gap < 2 ? 4 : gap < 16 ? 7 : gap < 4096 ? 15 : 3 + varintBits(gap);
            const uint16_t key = static_cast<uint16_t>(d.mask | d.codeDeltas << 8);
            const auto known = std::find(shapes.begin(), shapes.end(), key);
            const bool common = d.mask != 0 && (d.mask & ~(FieldPositionDelta | kCodeDeltaFields)) == 0;
            const double shape = known != shapes.end() ? 2 : (common ? 6 : 10) + std::popcount(static_cast<unsigned>(d.mask & kCodeDeltaFields));
            if (known != shapes.end()) std::rotate(shapes.begin(), known, known + 1);
            else shapes.insert(shapes.begin(), key);
            if (shapes.size() > 2) shapes.pop_back();
            previous = d.id;
            double pos = (d.mask & FieldPosition) ? 48 : 0;
            if (d.mask & FieldPositionDelta) {
                const auto hit = std::find(recent.begin(), recent.end(), d.positionDelta);
                pos = hit != recent.end() ? 2 : 1 + positionDeltaBits(d.positionDelta);
                if (hit != recent.end()) std::rotate(recent.begin(), hit, hit + 1);
                else recent.insert(recent.begin(), d.positionDelta);
                if (recent.size() > 2) recent.pop_back();
            }
            const double dir = !(d.mask & FieldDirection) ? 0
                               : (d.codeDeltas & FieldDirection) ? codeDeltaBits(d.directionDelta[0]) + codeDeltaBits(d.directionDelta[1])
                                                                 : 24;
            double in = 0;
            if (d.mask & FieldIntensity) {
                in = 32;
                if (d.codeDeltas & FieldIntensity) in = codeDeltaBits(d.intensityDelta[0]) + codeDeltaBits(d.intensityDelta[1]) + codeDeltaBits(d.intensityDelta[2]);
            }
            const double range = !(d.mask & FieldRange) ? 0 : (d.codeDeltas & FieldRange) ? codeDeltaBits(d.rangeDelta) : 16;
            idBits += id, shapeBits += shape, posBits += pos, dirBits += dir, intensityBits += in, rangeBits += range;
            counted += id + shape + pos + dir + in + range;
            for (int b = 0; b < 8; ++b) {
                if (d.mask & (1 << b)) ++withField[b];
                if (d.codeDeltas & (1 << b)) ++asCodeChange[b];
            }
        }
        deltas += u.deltas.size();
        restBits += total - counted;  // type, cone, the update header, the final byte's padding
    }
    if (!deltas) return;
    const double n = static_cast<double>(deltas);
    std::printf("  bits per changed light (position deltas + compact): id %.2f, shape %.2f, position %.2f, direction %.2f, intensity %.2f, "
                "range %.2f, type/cone/update header %.2f, frame header %.2f\n",
                idBits / n, shapeBits / n, posBits / n, dirBits / n, intensityBits / n, rangeBits / n, restBits / n, frameBits / n);
    const char* names[8] = {"type", "position", "direction", "intensity", "range", "cone", "position delta", "removed"};
    std::printf("  share of changed lights carrying:");
    for (int b = 0; b < 8; ++b) {
        if (!withField[b]) continue;
        std::printf(" %s %.0f%%", names[b], 100.0 * static_cast<double>(withField[b]) / n);
        if (asCodeChange[b]) std::printf(" (%.0f%% as code change)", 100.0 * static_cast<double>(asCodeChange[b]) / n);
    }
    std::printf("  (%zu updates)\n", updates);
}

void wireTable(const char* name, const std::vector<std::vector<Light>>& ticks, const protocol::Bounds& bounds, double hz) {
    const double seconds = static_cast<double>(ticks.size() - 1) / hz;
    std::printf("\n%s: %zu lights, %zu ticks at %.0f Hz\n", name, ticks[0].size(), ticks.size() - 1, hz);
    std::printf("  %-31s %8s %12s %14s %14s %12s\n", "encoding", "updates", "changed/upd", "bytes/changed", "light B/s/client", "vs float32");
    const struct {
        const char* label;
        UpdateEncoding enc;
    } encodings[] = {{"base (absolute fields)", {false, true, false, false}},
                     {"+ position deltas", {true, true, false, false}},
                     {"+ position deltas + zstd", {true, true, true, false}},
                     {"+ position deltas + compact", {true, true, false, true}},
                     {"+ pos. deltas + compact + zstd", {true, true, true, true}}};
    for (const auto& e : encodings) {
        const WireStats s = measureWire(ticks, bounds, e.enc);
        const double perChanged = s.changed ? static_cast<double>(s.bytes) / static_cast<double>(s.changed) : 0.0;
        std::printf("  %-31s %8zu %12.1f %14.2f %14.0f %11.2fx\n", e.label, s.updates,
                    s.updates ? static_cast<double>(s.changed) / static_cast<double>(s.updates) : 0.0, perChanged,
                    static_cast<double>(s.bytes) / seconds, s.bytes ? static_cast<double>(s.naive) / static_cast<double>(s.bytes) : 0.0);
    }
    breakdownTable(ticks, bounds);
}

void cpuTable(const std::vector<std::vector<Light>>& ticks, const protocol::Bounds& bounds, size_t clientCount, double hz) {
    test::raiseDescriptorLimit();
    test::TestServer server(ticks[0], SessionLimits{}, static_cast<uint32_t>(clientCount + 16), bounds);
    test::LoadClients clients(server.port(), clientCount, protocol::kKnownCapabilities);
    const uint64_t v0 = server.version();
    test::waitFor([&] { return clients.convergedTo(v0, ticks[0].size()) == clientCount; }, std::chrono::seconds(60));
    const uint64_t updates0 = server.totals().updatesSent;
    const uint64_t bytes0 = server.totals().bytesSent;
    // LightState::replace is the shared per-tick cost (paid once for all clients): measured alone on
    // a scratch state with the same inputs, and subtracted from the io thread's time.
    double solveCpu = 0.0;
    {
        LightState scratch(protocol::QuantizationContext{bounds});
        scratch.replace(ticks[0]);
        const double a = threadCpuSeconds();
        for (size_t i = 1; i < ticks.size(); ++i) scratch.replace(ticks[i]);
        solveCpu = threadCpuSeconds() - a;
    }
    double ioCpu = 0.0;
    const auto period = std::chrono::duration<double>(1.0 / hz);
    for (size_t i = 1; i < ticks.size(); ++i) {
        const auto t0 = std::chrono::steady_clock::now();
        const double c0 = server.call([] { return threadCpuSeconds(); });
        server.setLights(ticks[i]);
        std::this_thread::sleep_until(t0 + period);
        const double c1 = server.call([] { return threadCpuSeconds(); });
        ioCpu += c1 - c0;
    }
    const double serveCpu = std::max(0.0, ioCpu - solveCpu);
    const uint64_t updates = server.totals().updatesSent - updates0;
    const double seconds = static_cast<double>(ticks.size() - 1) / hz;
    const double perUpdate = updates ? serveCpu / static_cast<double>(updates) : 0.0;
    std::printf("\nserver CPU with %zu clients at %.0f Hz on %zu lights (one moving light):\n", clientCount, hz, ticks[0].size());
    std::printf("  updates sent %llu (%.1f per client per s), %.1f MB/s total\n", static_cast<unsigned long long>(updates),
                static_cast<double>(updates) / static_cast<double>(clientCount) / seconds,
                static_cast<double>(server.totals().bytesSent - bytes0) / seconds / 1e6);
    std::printf("  io-thread CPU for serving: %.3f s over %.1f s (%.0f %% of a core); LightState::replace: %.3f s\n", serveCpu, seconds,
                100.0 * serveCpu / seconds, solveCpu);
    std::printf("  CPU per client per update: %.2f us -> one core serves %.0f clients at %.0f updates/s\n", 1e6 * perUpdate,
                perUpdate > 0 ? 1.0 / (perUpdate * hz) : 0.0, hz);
}

}  // namespace

int main(int argc, char** argv) {
    unsigned long long vpls = 4096, ticks = 30, clients = 1000;
    std::string sceneName = "atrium";
    lw::bench::BenchFlags flags("net_bench",
                                "net_bench: bytes per changed VPL and per client on the wire (base, field deltas, zstd, compact\n"
                                "layout), and the server's CPU per client per update with C loopback clients at 10 Hz.",
                                "usage: net_bench [--vpls N] [--ticks T] [--clients C] [--scene NAME]\n",
                                "  --vpls N      VPLs the server solves for (default 4096)\n"
                                "  --ticks T     solver ticks for the wire tables (default 30)\n"
                                "  --clients C   loopback clients for the CPU figure (default 1000)\n"
                                "  --scene NAME  a scene of the build's scenes folder (default atrium)\n");
    flags.number("--vpls", vpls, 1, 1u << 24);
    flags.number("--ticks", ticks, 2, 100000);
    flags.number("--clients", clients, 1, 100000);
    flags.text("--scene", sceneName);
    if (const int rc = flags.parse(argc, argv); rc >= 0) return rc;
    lw::log::setLevel(lw::log::Level::Error);  // 1000 sessions closing at the end would each warn
    constexpr double kHz = 10.0;
    Scene scene;
    try {
        scene = loadScene(std::string(LIGHTWIRE_SCENES_DIR) + "/" + sceneName + "/" + sceneName + ".gltf");
    } catch (const SceneError& e) {
        std::fprintf(stderr, "net_bench: %s\n", e.what());
        return 2;
    }
    const protocol::Bounds bounds = quantizationBoundsFor(scene);

    Scene still = scene;
    for (auto& l : still.lights) l.animation = {};
    wireTable("static scene", solveTicks(still, vpls, ticks, kHz), bounds, kHz);

    const auto oneMoving = solveTicks(scene, vpls, ticks, kHz);
    wireTable("one moving light (the scene's own animation)", oneMoving, bounds, kHz);

    Scene allMoving = scene;
    for (auto& l : allMoving.lights) {
        if (!l.light.isLocal() || l.animation.animated()) continue;
        // A slow 0.25 m orbit around where each light stands: everything moves a little each tick.
        l.animation.orbit = true;
        l.animation.orbitCenter = l.light.position;
        l.animation.orbitRadius = 0.25f;
        l.animation.orbitPeriodSeconds = 10.0f;
    }
    Scene allMovingBounds = allMoving;
    wireTable("all lights moving", solveTicks(allMoving, vpls, ticks, kHz), quantizationBoundsFor(allMovingBounds), kHz);

    if (clients > 0) cpuTable(oneMoving, bounds, clients, kHz);
    return 0;
}
