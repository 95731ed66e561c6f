#pragma once
// The server's network side: accepts clients on one Asio io_context thread, owns their sessions
// and tells them when the shared light state advances. A failing client only ends its own session.
#include <cstdint>
#include <memory>
#include <set>
#include <string>

#include <asio.hpp>

#include "server/session.h"

namespace lw {

class LightState;

struct ListenOptions {
    std::string bindAddress = "127.0.0.1";  // loopback by default: exposing the server is a choice
    uint16_t port = 0;                      // 0: the OS picks one, reported by port()
    uint32_t maxClients = 1024;
};

struct ServerTotals {
    uint64_t clientsAccepted = 0;
    uint64_t clientsRejected = 0;
    uint64_t bytesSent = 0;  // of sessions that have ended, plus live ones at the time of asking
    uint64_t lightBytesSent = 0;
    uint64_t updatesSent = 0;
    uint64_t bytesReceived = 0;
    uint64_t clientsDropped = 0;  // sessions closed by an error (either side), not a clean disconnect
};

class LightingServer {
public:
    // Throws std::system_error naming the address when it cannot listen.
    LightingServer(asio::io_context& io, ListenOptions listen, SessionLimits limits, const LightState& state, protocol::Welcome welcome);

    uint16_t port() const { return port_; }
    size_t clientCount() const { return sessions_.size(); }
    ServerTotals totals() const;
    // Call on the io thread after the light state changed.
    void lightsChanged();
    // The oldest version any streaming client has acknowledged (for pruning removed lights).
    uint64_t oldestAckedVersion() const;
    // Sum of the sessions' own memory (LightState holds the shared part).
    size_t sessionMemoryBytes() const;
    void stop();

private:
    void acceptNext();

    asio::io_context& io_;
    asio::ip::tcp::acceptor acceptor_;
    asio::steady_timer acceptRetry_;
    ListenOptions listen_;
    SessionLimits limits_;
    const LightState& state_;
    protocol::Welcome welcome_;
    std::set<std::shared_ptr<Session>> sessions_;
    uint16_t port_ = 0;
    ServerTotals ended_;
    bool stopping_ = false;
};

}  // namespace lw
