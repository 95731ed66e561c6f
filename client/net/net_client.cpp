#include "client/net/net_client.h"

#include <condition_variable>

#include <asio.hpp>
#include <fmt/format.h>

#include "protocol/frame.h"
#include "shared/log.h"

namespace lw {

const char* toString(LinkState state) {
    switch (state) {
        case LinkState::Connecting: return "connecting";
        case LinkState::Handshaking: return "handshaking";
        case LinkState::Streaming: return "streaming";
        case LinkState::Failed: return "failed";
        case LinkState::Stopped: return "stopped";
    }
    return "unknown";
}

struct NetClient::Impl {
    Impl(NetClientOptions o, LightTable& t, std::atomic<LinkState>& s)
        : options(std::move(o)), table(t), state(s), socket(io), resolver(io), timer(io), keepAlive(io), backoff(options.minBackoff) {}

    NetClientOptions options;
    LightTable& table;
    std::atomic<LinkState>& state;
    asio::io_context io;
    asio::ip::tcp::socket socket;
    asio::ip::tcp::resolver resolver;
    asio::steady_timer timer;
    asio::steady_timer keepAlive;
    std::chrono::milliseconds backoff;
    protocol::FrameReader reader;
    protocol::QuantizationContext quantization;
    std::array<uint8_t, 64 * 1024> buffer{};
    std::deque<std::vector<uint8_t>> writes;
    std::thread thread;

    mutable std::mutex mutex;  // guards stats, error, and the condition below
    std::condition_variable changed;
    NetStats stats;
    std::string error;

    // Parts of a multipart update received so far (kCapabilityMultipart); applied when complete.
    protocol::LightUpdate partial;
    uint32_t partsHave = 0, partsTotal = 0;
    std::chrono::steady_clock::time_point lastReceive;

    void setState(LinkState s) {
        LinkState was;
        {
            std::lock_guard lock(mutex);
            was = state;
            state = s;
        }
        // The connection state is what a user of a headless client sees of the link (DESIGN.md).
        if (was != s) log::info("link {}:{}: {} -> {}", options.host, options.port, toString(was), toString(s));
        changed.notify_all();
    }
    void setError(std::string e) {
        std::lock_guard lock(mutex);
        error = std::move(e);
    }

    void connect() {
        setState(LinkState::Connecting);
        reader = protocol::FrameReader(protocol::FrameReaderLimits{protocol::kMaxFrameBytes, (options.capabilities & protocol::kCapabilityZstd) != 0});
        writes.clear();
        partial = {};
        partsHave = partsTotal = 0;
        socket = asio::ip::tcp::socket(io);
        asio::error_code ec;
        const auto address = asio::ip::make_address(options.host, ec);
        if (!ec) return connectTo({asio::ip::tcp::endpoint(address, options.port)});
        // A host name: resolve it on every attempt (addresses may change while the client waits).
        resolver.async_resolve(options.host, std::to_string(options.port),
                               [this](const asio::error_code& e, const asio::ip::tcp::resolver::results_type& results) {
                                   if (e) return lost(fmt::format("cannot resolve {}: {}", options.host, e.message()));
                                   std::vector<asio::ip::tcp::endpoint> endpoints;
                                   for (const auto& r : results) endpoints.push_back(r.endpoint());
                                   connectTo(std::move(endpoints));
                               });
    }

    // Tries each endpoint in turn (a name can resolve to IPv6 and IPv4 addresses).
    void connectTo(std::vector<asio::ip::tcp::endpoint> endpoints) {
        asio::async_connect(socket, endpoints, [this](const asio::error_code& e, const asio::ip::tcp::endpoint&) {
            if (e) return lost(fmt::format("cannot connect to {}:{}: {}", options.host, options.port, e.message()));
            asio::error_code ignored;
            socket.set_option(asio::ip::tcp::no_delay(true), ignored);
            {
                std::lock_guard lock(mutex);
                stats.connects++;
            }
            setState(LinkState::Handshaking);
            protocol::Hello hello;
            hello.lightBudget = options.lightBudget;
            hello.bandwidthBytesPerSecond = options.bandwidthBytesPerSecond;
            hello.authToken = options.authToken;
            hello.clientName = options.clientName;
            hello.capabilities = options.capabilities;
            lastReceive = std::chrono::steady_clock::now();
            send(hello);
            read();
            armKeepAlive();
        });
    }

    template <class M>
    void send(const M& message) {
        writes.push_back(protocol::encodeFrame(message, quantization));
        if (writes.size() == 1) writeNext();
    }

    void writeNext() {
        asio::async_write(socket, asio::buffer(writes.front()), [this](const asio::error_code& e, size_t) {
            if (e) return;  // the read side notices the loss and reconnects
            writes.pop_front();
            if (!writes.empty()) writeNext();
        });
    }

    void armKeepAlive() {
        // The server drops peers that go silent; a keep-alive every second proves this one is alive.
        keepAlive.expires_after(std::chrono::seconds(1));
        keepAlive.async_wait([this](const asio::error_code& e) {
            if (e || !socket.is_open()) return;
            const auto silent = std::chrono::steady_clock::now() - lastReceive;
            if (silent >= options.serverSilenceTimeout)
                return lost(fmt::format("nothing from {}:{} for {} ms", options.host, options.port,
                                        std::chrono::duration_cast<std::chrono::milliseconds>(silent).count()));
            send(protocol::KeepAlive{0});
            armKeepAlive();
        });
    }

    void read() {
        socket.async_read_some(asio::buffer(buffer), [this](const asio::error_code& e, size_t n) {
            if (e) return lost(e == asio::error::eof ? std::string("server closed the connection") : fmt::format("read failed: {}", e.message()));
            {
                std::lock_guard lock(mutex);
                stats.bytesReceived += n;
            }
            lastReceive = std::chrono::steady_clock::now();
            reader.feed(std::span<const uint8_t>(buffer.data(), n));
            protocol::Frame frame;
            for (;;) {
                const auto status = reader.next(frame);
                if (status == protocol::FrameReader::Status::NeedMore) break;
                if (status == protocol::FrameReader::Status::Error) return lost(fmt::format("bad frame from server: {}", reader.errorText()));
                if (!handle(frame)) return;
            }
            read();
        });
    }

    // Returns false when the connection was ended.
    bool handle(const protocol::Frame& frame) {
        switch (frame.type) {
            case protocol::MessageType::Welcome: {
                protocol::Welcome w;
                if (!protocol::decode(frame, w, quantization)) return lost("malformed Welcome"), false;
                if (w.version != protocol::kProtocolVersion) {
                    fail(fmt::format("server {}:{} speaks protocol version {}, this client speaks {}", options.host, options.port, w.version,
                                     protocol::kProtocolVersion),
                         false);
                    return false;
                }
                quantization.sceneBounds = w.sceneBounds;
                if (options.expectedSceneHash && w.sceneHash != options.expectedSceneHash)
                    log::warn("server {}:{} serves a different scene (hash {:016x}, this client loaded {:016x}); lights may not fit the geometry",
                              options.host, options.port, w.sceneHash, options.expectedSceneHash);
                backoff = options.minBackoff;
                setState(LinkState::Streaming);
                log::info("connected to {} at {}:{}", w.serverName, options.host, options.port);
                return true;
            }
            case protocol::MessageType::LightUpdate:
            case protocol::MessageType::LightUpdateCompact: {
                protocol::LightUpdate u;
                if (state != LinkState::Streaming || partsTotal != 0 || !layoutAnnounced(frame.type) || !protocol::decode(frame, u, quantization))
                    return lost("malformed LightUpdate"), false;
                countLightBytes(frame);
                return applyAndAck(u);
            }
            case protocol::MessageType::LightUpdatePart:
            case protocol::MessageType::LightUpdatePartCompact: {
                protocol::LightUpdatePart p;
                if (state != LinkState::Streaming || !layoutAnnounced(frame.type) || !protocol::decode(frame, p, quantization))
                    return lost("malformed LightUpdatePart"), false;
                countLightBytes(frame);
                // Parts arrive in order, all with the versions of part 0; anything else is a broken server.
                if (p.part != partsHave || (partsHave > 0 && (p.partCount != partsTotal || p.update.baseVersion != partial.baseVersion ||
                                                              p.update.version != partial.version)))
                    return lost(fmt::format("part {} of {} out of sequence", p.part, p.partCount)), false;
                if (partsHave == 0) {
                    partial = std::move(p.update);
                    partsTotal = p.partCount;
                } else {
                    if (!partial.deltas.empty() && !p.update.deltas.empty() && p.update.deltas.front().id <= partial.deltas.back().id)
                        return lost("parts overlap"), false;
                    partial.deltas.insert(partial.deltas.end(), p.update.deltas.begin(), p.update.deltas.end());
                }
                if (++partsHave < partsTotal) return true;
                protocol::LightUpdate whole = std::move(partial);
                partial = {};
                partsHave = partsTotal = 0;
                return applyAndAck(whole);
            }
            case protocol::MessageType::KeepAlive: return true;
            case protocol::MessageType::Error: {
                protocol::ErrorMessage m;
                if (!protocol::decode(frame, m, quantization)) return lost("malformed Error frame"), false;
                const bool permanent = m.code == protocol::ErrorCode::VersionMismatch || m.code == protocol::ErrorCode::Unauthorized ||
                                       m.code == protocol::ErrorCode::BadMagic;
                fail(fmt::format("server {}:{} refused: {} ({})", options.host, options.port, m.text, protocol::toString(m.code)), !permanent);
                return false;
            }
            default: return lost(fmt::format("unexpected frame type {}", static_cast<int>(frame.type))), false;
        }
    }

    void countLightBytes(const protocol::Frame& frame) {
        std::lock_guard lock(mutex);
        stats.lightBytesReceived += protocol::kFrameHeaderBytes + frame.payload.size();
    }

    // The compact layout only after announcing kCapabilityFieldDeltas, as with zstd (frame.h).
    bool layoutAnnounced(protocol::MessageType type) const {
        const bool compact = type == protocol::MessageType::LightUpdateCompact || type == protocol::MessageType::LightUpdatePartCompact;
        return !compact || (options.capabilities & protocol::kCapabilityFieldDeltas) != 0;
    }

    bool applyAndAck(const protocol::LightUpdate& u) {
        std::string why;
        if (!table.apply(u, quantization, why)) return lost(fmt::format("cannot apply update: {}", why)), false;
        {
            std::lock_guard lock(mutex);
            stats.updatesApplied++;
            stats.lightsReceived += u.deltas.size();
        }
        changed.notify_all();
        send(protocol::Ack{u.version});
        return true;
    }

    // The connection is gone but may come back: keep the lights, retry after a growing pause.
    void lost(const std::string& why) { fail(why, true); }

    void fail(const std::string& why, bool retry) {
        asio::error_code ignored;
        keepAlive.cancel();
        socket.close(ignored);
        setError(why);
        if (!retry || !options.reconnect) {
            log::error("{}", why);
            setState(LinkState::Failed);
            return;
        }
        log::warn("{}; retrying in {} ms", why, backoff.count());
        setState(LinkState::Connecting);
        timer.expires_after(backoff);
        backoff = std::min(backoff * 2, options.maxBackoff);
        timer.async_wait([this](const asio::error_code& e) {
            if (!e) connect();
        });
    }
};

NetClient::NetClient(NetClientOptions options, LightTable& table) : impl_(std::make_unique<Impl>(std::move(options), table, state_)) {
    impl_->connect();
    impl_->thread = std::thread([this] { impl_->io.run(); });
}

NetClient::~NetClient() {
    asio::post(impl_->io, [this] {
        asio::error_code ignored;
        impl_->timer.cancel();
        impl_->keepAlive.cancel();
        impl_->resolver.cancel();
        impl_->socket.close(ignored);
        impl_->io.stop();
    });
    if (impl_->thread.joinable()) impl_->thread.join();
    state_ = LinkState::Stopped;
}

NetStats NetClient::stats() const {
    std::lock_guard lock(impl_->mutex);
    return impl_->stats;
}

std::string NetClient::lastError() const {
    std::lock_guard lock(impl_->mutex);
    return impl_->error;
}

bool NetClient::waitForLights(std::chrono::milliseconds timeout) {
    std::unique_lock lock(impl_->mutex);
    return impl_->changed.wait_for(lock, timeout, [this] { return impl_->stats.updatesApplied > 0 || state_ == LinkState::Failed; }) &&
           impl_->stats.updatesApplied > 0;
}

}  // namespace lw
