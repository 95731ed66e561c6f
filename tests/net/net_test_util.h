#pragma once
// Helpers for the network tests: an in-process lighting server (the real LightState, LightingServer
// and Session code on its own io thread, fed with synthetic lights so no solver runs) and a blocking
// raw-socket peer that can say anything, hostile things included. Everything runs on 127.0.0.1 and
// every wait is bounded.
#include <sys/resource.h>

#include <chrono>
#include <future>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include <asio.hpp>

#include "protocol/frame.h"
#include "server/light_state.h"
#include "server/lighting_server.h"
#include "shared/light.h"

namespace lw::test {

inline const protocol::Bounds kTestBounds{glm::vec3(-10.0f), glm::vec3(10.0f)};

// A VPL on a 3D grid; `t` moves it along a small circle, as a VPL moves when its light moves a bit.
Light gridVpl(uint32_t id, float t = 0.0f);
std::vector<Light> gridVpls(size_t count, float t = 0.0f);

class TestServer {
public:
    explicit TestServer(std::vector<Light> lights, SessionLimits limits = {}, uint32_t maxClients = 1024,
                        protocol::Bounds bounds = kTestBounds);
    ~TestServer();

    uint16_t port() const { return port_; }
    // Runs `f` on the io thread and waits for it.
    template <class F>
    auto call(F f) -> decltype(f()) {
        std::packaged_task<decltype(f())()> task(std::move(f));
        auto result = task.get_future();
        asio::post(io_, [&task] { task(); });
        return result.get();
    }
    void setLights(const std::vector<Light>& lights);
    uint64_t version() { return call([this] { return state_.version(); }); }
    ServerTotals totals() { return call([this] { return server_->totals(); }); }
    size_t clients() { return call([this] { return server_->clientCount(); }); }
    LightState& state() { return state_; }  // io thread only (inside call)

private:
    asio::io_context io_;
    asio::executor_work_guard<asio::io_context::executor_type> work_;
    LightState state_;
    protocol::Welcome welcome_;
    std::unique_ptr<LightingServer> server_;
    std::thread thread_;
    uint16_t port_ = 0;
};

// A blocking TCP peer on loopback.
class RawPeer {
public:
    explicit RawPeer(uint16_t port, int receiveBufferBytes = 0);
    ~RawPeer();
    bool connected() const { return fd_ >= 0; }
    bool sendBytes(const std::vector<uint8_t>& bytes);
    template <class M>
    bool sendMessage(const M& m) {
        return sendBytes(protocol::encodeFrame(m));
    }
    // The next frame, or nothing on close/timeout/garbage.
    std::optional<protocol::Frame> readFrame(std::chrono::milliseconds timeout);
    // Reads until the server closes (or `timeout`); the first Error frame's code, if any.
    protocol::ErrorCode readUntilClosed(std::chrono::milliseconds timeout, bool* closed = nullptr);
    void close();

private:
    int fd_ = -1;
    // Accepts compressed frames: testHello announces every capability, zstd included.
    protocol::FrameReader reader_{protocol::FrameReaderLimits{protocol::kMaxFrameBytes, true}};
};

protocol::Hello testHello(uint32_t capabilities = protocol::kKnownCapabilities);

// Waits until `pred` holds or `timeout` passes; returns pred().
template <class P>
bool waitFor(P pred, std::chrono::milliseconds timeout) {
    const auto end = std::chrono::steady_clock::now() + timeout;
    while (!pred()) {
        if (std::chrono::steady_clock::now() > end) return pred();
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return true;
}

// Raises this process's descriptor limit to its hard limit; returns the new soft limit.
rlim_t raiseDescriptorLimit();
// VmRSS of a process in KiB (-1 if unreadable).
long residentKiB(int pid);

}  // namespace lw::test
