#pragma once
// One connected client: handshake, then flow-controlled light updates (thesis §4.2: "minimal sets
// of changes are transmitted to clients when they are ready to receive an update"). A client is
// ready when it has acknowledged the update in flight, so a slow link gets fewer, larger updates
// that coalesce everything that changed meanwhile, never a growing queue.
//
// What a hostile or broken peer can cost is bounded per session: a 4 KiB read buffer and one client
// frame (SessionLimits::maxClientFrameBytes), frames at a token-bucket rate, silence for idleTimeout,
// a stalled socket for stallTimeout; the update bytes it waits on are shared with every other client
// at the same version (LightState::encodedChangesSince), so a client that falls behind holds at most
// one update, never a queue of them.
#include <chrono>
#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include <asio.hpp>

#include "protocol/frame.h"
#include "protocol/messages.h"
#include "server/light_state.h"

namespace lw {

struct SessionLimits {
    std::string authToken;                      // empty: none required
    size_t maxQueuedBytes = 256u << 10;         // small frames (keep-alives, errors) not yet written
    uint32_t maxClientFrameBytes = 4096;        // a Hello with the longest token and name is < 400 bytes
    double maxFramesPerSecond = 200.0;          // token bucket: sustained client frames per second...
    double frameBurst = 400.0;                  // ...and the burst above it
    std::chrono::milliseconds keepAlive{1000};  // server -> client when nothing else was sent
    std::chrono::milliseconds handshakeTimeout{5000};
    std::chrono::milliseconds idleTimeout{10000};   // no byte from the client (it sends one each second)
    std::chrono::milliseconds stallTimeout{10000};  // a write that makes no progress: the client stopped reading
    // SO_SNDBUF per client socket; 0 keeps the OS default (Linux autotunes up to tcp_wmem's maximum,
    // 4 MiB). Kernel buffers are per-client memory too; a smaller value also makes a stalled reader
    // visible sooner.
    int socketSendBufferBytes = 0;
};

struct SessionCounters {
    uint64_t bytesSent = 0;
    uint64_t lightBytesSent = 0;  // of LightUpdate / LightUpdatePart frames
    uint64_t updatesSent = 0;
    uint64_t lightsSent = 0;
    uint64_t bytesReceived = 0;
};

// Equal strings, in time that depends on the lengths only (never on where they differ), so a token
// cannot be guessed byte by byte from response times.
bool constantTimeEqual(std::string_view a, std::string_view b);

class Session : public std::enable_shared_from_this<Session> {
public:
    using ClosedCallback = std::function<void(Session&, const std::string& reason)>;

    Session(asio::ip::tcp::socket socket, const LightState& state, const protocol::Welcome& welcome, const SessionLimits& limits,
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
    // Bytes this session holds on its own (not the shared solution or shared update frames).
    size_t memoryEstimateBytes() const;

private:
    enum class Phase { AwaitHello, Streaming, Closed };

    void readMore();
    void handleFrame(const protocol::Frame& frame);
    void handleHello(const protocol::Hello& hello);
    void maybeSendUpdate();
    template <class M>
    void send(const M& message);
    void enqueue(std::shared_ptr<const std::vector<uint8_t>> frame, bool light);
    void writeMore();
    void armWatchdog();
    void shutdown(const std::string& reason);

    struct Pending {
        std::shared_ptr<const std::vector<uint8_t>> bytes;
        bool light = false;  // shared update frame: not counted against maxQueuedBytes
    };

    asio::ip::tcp::socket socket_;
    asio::steady_timer timer_;
    asio::steady_timer paceTimer_;
    const LightState& state_;
    const protocol::Welcome& welcome_;
    const SessionLimits& limits_;
    ClosedCallback onClosed_;
    std::string peer_;
    std::string clientName_;
    protocol::FrameReader reader_;
    // Clients send small frames only; 4 KiB per read keeps 1000 sessions at 4 MB of buffers.
    std::array<uint8_t, 4096> readBuffer_{};
    std::deque<Pending> writeQueue_;
    size_t writeOffset_ = 0;  // bytes of writeQueue_.front() already written
    size_t queuedPrivateBytes_ = 0;
    bool writing_ = false;
    bool closeAfterWrite_ = false;
    bool paceArmed_ = false;
    Phase phase_ = Phase::AwaitHello;
    UpdateEncoding encoding_;
    uint32_t lightBudget_ = 0;
    uint32_t bandwidth_ = 0;        // bytes per second; 0: unlimited
    std::vector<uint32_t> held_;    // budget clients: ids they hold at ackedVersion_
    std::vector<uint32_t> sending_;  // budget clients: ids they will hold once the update in flight is acked
    uint64_t ackedVersion_ = 0;
    uint64_t inFlightVersion_ = 0;
    bool updateInFlight_ = false;
    double frameTokens_ = 0.0;
    using Clock = std::chrono::steady_clock;
    Clock::time_point lastTokenTime_{};
    Clock::time_point lastSend_{};
    Clock::time_point lastReceive_{};
    Clock::time_point lastWriteProgress_{};
    Clock::time_point nextUpdateAllowed_{};
    SessionCounters counters_;
};

}  // namespace lw
