#pragma once
// A TCP proxy on loopback that injects the faults a real network has: dropped connections, stalls,
// truncated streams (a frame cut mid-way, then the connection gone), and a throttled server->client
// direction (a slow link). It runs on its own thread; faults are switched on and off while clients
// are connected, and every fault is random but seeded, so a failure can be replayed.
#include <atomic>
#include <cstdint>
#include <memory>
#include <random>
#include <set>
#include <thread>

#include <asio.hpp>

namespace lw::test {

struct FaultRates {
    double dropPerChunk = 0.0;      // close both sides before forwarding a chunk
    double truncatePerChunk = 0.0;  // forward a random prefix of a chunk, then close
    double stallPerChunk = 0.0;     // hold a chunk for stallMillis before forwarding
    int stallMillis = 800;
};

class FaultProxy {
public:
    FaultProxy(uint16_t upstreamPort, uint32_t seed);
    ~FaultProxy();
    uint16_t port() const { return port_; }
    void setFaults(const FaultRates& rates);
    // Server -> client bytes per second; 0: unthrottled.
    void setThrottle(uint64_t bytesPerSecond) { throttle_ = bytesPerSecond; }
    // Closes every connection now (as a network that goes away).
    void dropAll();
    uint64_t faultsInjected() const { return faults_; }
    uint64_t bytesToClients() const { return toClients_; }

    struct Link;

private:
    friend struct Link;
    void acceptNext();

    asio::io_context io_;
    asio::executor_work_guard<asio::io_context::executor_type> work_;
    asio::ip::tcp::acceptor acceptor_;
    uint16_t upstream_;
    uint16_t port_ = 0;
    std::mt19937 rng_;
    FaultRates rates_;  // io thread
    std::atomic<uint64_t> throttle_{0};
    std::atomic<uint64_t> faults_{0};
    std::atomic<uint64_t> toClients_{0};
    std::set<std::shared_ptr<Link>> links_;
    std::thread thread_;
};

}  // namespace lw::test
