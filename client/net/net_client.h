#pragma once
// The client's link to the lighting server, on its own thread: connects (and reconnects with
// backoff), shakes hands, applies light updates to a LightTable and acknowledges each one, which is
// what tells the server this client is ready for the next (thesis §4.2 flow control).
#include <atomic>
#include <chrono>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "client/net/light_table.h"

namespace lw {

enum class LinkState : uint8_t {
    Connecting,   // no connection yet, or trying again after a loss
    Handshaking,  // TCP up, waiting for Welcome
    Streaming,    // Welcome received; lights arrive as the server sends them
    Failed,       // the server refused this client for good (version, auth): no retries
    Stopped,
};
const char* toString(LinkState state);

struct NetClientOptions {
    std::string host = "127.0.0.1";
    uint16_t port = 7447;
    std::string authToken;
    std::string clientName = "lightwire-client";
    uint32_t lightBudget = 0;  // 0: all lights
    uint32_t bandwidthBytesPerSecond = 0;
    uint64_t expectedSceneHash = 0;  // 0: do not check
    std::chrono::milliseconds minBackoff{100};
    std::chrono::milliseconds maxBackoff{5000};
    bool reconnect = true;
    // Features announced in Hello (protocol/messages.h); tests clear bits to play an older client.
    uint32_t capabilities = protocol::kKnownCapabilities;
    // A server sends a keep-alive each second; this long without a byte means the link is dead
    // even if TCP has not noticed (half-open), so reconnect.
    std::chrono::milliseconds serverSilenceTimeout{5000};
};

struct NetStats {
    uint64_t bytesReceived = 0;
    uint64_t updatesApplied = 0;
    uint64_t lightsReceived = 0;  // deltas, summed over updates
    uint64_t connects = 0;
    uint64_t lightBytesReceived = 0;  // LightUpdate / LightUpdatePart frames, headers included
};

class NetClient {
public:
    NetClient(NetClientOptions options, LightTable& table);
    ~NetClient();  // stops the thread and closes the connection
    NetClient(const NetClient&) = delete;
    NetClient& operator=(const NetClient&) = delete;

    LinkState state() const { return state_.load(); }
    NetStats stats() const;
    std::string lastError() const;
    // Blocks until at least one update has been applied, the link failed, or `timeout` passed.
    bool waitForLights(std::chrono::milliseconds timeout);

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
    std::atomic<LinkState> state_{LinkState::Connecting};
};

}  // namespace lw
