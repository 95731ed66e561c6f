#pragma once
// One connected client: handshake, then flow-controlled light updates (thesis §4.2: "minimal sets
// of changes are transmitted to clients when they are ready to receive an update"). A client is
// ready when it has acknowledged the update in flight, so a slow link gets fewer, larger updates
// that coalesce everything that changed meanwhile, never a growing queue.
#include <chrono>
#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <asio.hpp>

#include "protocol/frame.h"
#include "protocol/messages.h"

namespace lw {

class LightState;

struct SessionLimits {
    std::string authToken;             // empty: none required
    size_t maxQueuedBytes = 8u << 20;  // a client whose unsent bytes exceed this is dropped as slow
    std::chrono::milliseconds keepAlive{1000};
    std::chrono::milliseconds handshakeTimeout{5000};
};

struct SessionCounters {
    uint64_t bytesSent = 0;
    uint64_t updatesSent = 0;
    uint64_t lightsSent = 0;
};

class Session : public std::enable_shared_from_this<Session> {
public:
    using ClosedCallback = std::function<void(Session&, const std::string& reason)>;

    Session(asio::ip::tcp::socket socket, const LightState& state, const protocol::Welcome& welcome, SessionLimits limits,
            ClosedCallback onClosed);
    void start();
    // The light state advanced: send an update now if the client is ready.
    void lightsChanged();
    // Ends the session with an error frame carrying `code` (best effort), then closes.
    void close(protocol::ErrorCode code, const std::string& reason);

    const std::string& peer() const { return peer_; }
    const std::string& clientName() const { return clientName_; }
    uint64_t ackedVersion() const { return ackedVersion_; }
    bool streaming() const { return phase_ == Phase::Streaming; }
    const SessionCounters& counters() const { return counters_; }

private:
    enum class Phase { AwaitHello, Streaming, Closed };

    void readMore();
    void handleFrame(const protocol::Frame& frame);
    void handleHello(const protocol::Hello& hello);
    void maybeSendUpdate();
    template <class M>
    void send(const M& message);
    void writeMore();
    void armKeepAlive();
    void shutdown(const std::string& reason);

    asio::ip::tcp::socket socket_;
    asio::steady_timer timer_;
    const LightState& state_;
    protocol::Welcome welcome_;
    SessionLimits limits_;
    ClosedCallback onClosed_;
    std::string peer_;
    std::string clientName_;
    protocol::FrameReader reader_;
    std::array<uint8_t, 64 * 1024> readBuffer_{};
    std::deque<std::vector<uint8_t>> writeQueue_;
    size_t queuedBytes_ = 0;
    bool writing_ = false;
    bool closeAfterWrite_ = false;
    Phase phase_ = Phase::AwaitHello;
    uint64_t ackedVersion_ = 0;
    uint64_t inFlightVersion_ = 0;  // sent, not yet acknowledged; 0 when the client is ready
    bool updateInFlight_ = false;
    std::chrono::steady_clock::time_point lastSend_{};
    SessionCounters counters_;
};

}  // namespace lw
