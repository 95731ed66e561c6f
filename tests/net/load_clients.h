#pragma once
// Many lightweight protocol clients on one io_context thread (issue 4 load test): each is a socket, a
// FrameReader and a count, decoding every update and acknowledging it as NetClient does, without a
// light table (1000 tables of 4096 lights would measure the test, not the server).
#include <atomic>
#include <cstdint>
#include <memory>
#include <thread>
#include <vector>

#include <asio.hpp>

namespace lw::test {

class LoadClients {
public:
    LoadClients(uint16_t port, size_t count, uint32_t capabilities);
    ~LoadClients();
    size_t connected() const { return streaming_; }
    // Clients whose last applied update has `version` and hold `lights` lights.
    size_t convergedTo(uint64_t version, size_t lights);
    uint64_t failures() const { return failures_; }
    uint64_t bytesReceived() const { return bytes_; }
    void stop();

    struct Client;

private:
    asio::io_context io_;
    asio::executor_work_guard<asio::io_context::executor_type> work_;
    std::vector<std::shared_ptr<Client>> clients_;
    std::atomic<size_t> streaming_{0};
    std::atomic<uint64_t> failures_{0};
    std::atomic<uint64_t> bytes_{0};
    std::thread thread_;
    friend struct Client;
};

// GET `path` on 127.0.0.1:port with a raw socket; the whole response (status line, headers, body).
std::string httpGet(uint16_t port, const std::string& path);
// The value of a sample line "name value" in a Prometheus text body; NaN if absent.
double prometheusValue(const std::string& body, const std::string& name);

}  // namespace lw::test
