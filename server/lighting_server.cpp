#include "server/lighting_server.h"

#include <fmt/format.h>

#include "server/light_state.h"
#include "shared/log.h"

namespace lw {

LightingServer::LightingServer(asio::io_context& io, ListenOptions listen, SessionLimits limits, const LightState& state,
                               protocol::Welcome welcome)
    : io_(io), acceptor_(io), acceptRetry_(io), listen_(std::move(listen)), limits_(std::move(limits)), state_(state), welcome_(std::move(welcome)) {
    asio::error_code ec;
    const auto address = asio::ip::make_address(listen_.bindAddress, ec);
    if (ec) throw std::system_error(ec, fmt::format("--bind {}: not an IP address", listen_.bindAddress));
    const asio::ip::tcp::endpoint endpoint(address, listen_.port);
    acceptor_.open(endpoint.protocol());
    acceptor_.set_option(asio::ip::tcp::acceptor::reuse_address(true));
    acceptor_.bind(endpoint, ec);
    if (ec) throw std::system_error(ec, fmt::format("cannot listen on {}:{}", listen_.bindAddress, listen_.port));
    acceptor_.listen(asio::socket_base::max_listen_connections);
    port_ = acceptor_.local_endpoint().port();
    acceptNext();
}

void LightingServer::acceptNext() {
    acceptor_.async_accept([this](const asio::error_code& ec, asio::ip::tcp::socket socket) {
        if (stopping_) return;
        if (ec) {
            // EMFILE and friends: log and keep accepting; one bad accept must not stop the server. The
            // pause keeps an accept that fails at once (out of descriptors) from spinning a core.
            log::warn("accept failed: {}; retrying in 100 ms", ec.message());
            acceptRetry_.expires_after(std::chrono::milliseconds(100));
            acceptRetry_.async_wait([this](const asio::error_code& e) {
                if (!e && !stopping_) acceptNext();
            });
            return;
        }
        auto session = std::make_shared<Session>(std::move(socket), state_, welcome_, limits_, [this](Session& s, const std::string& reason) {
            log::info("{} ({}) gone: {}; {} bytes sent in {} updates", s.peer(), s.clientName().empty() ? "unnamed" : s.clientName(),
                      reason, s.counters().bytesSent, s.counters().updatesSent);
            ended_.bytesSent += s.counters().bytesSent;
            ended_.lightBytesSent += s.counters().lightBytesSent;
            ended_.updatesSent += s.counters().updatesSent;
            ended_.bytesReceived += s.counters().bytesReceived;
            if (reason != "disconnected") ended_.clientsDropped++;
            // Erase later: this runs inside the session's own handler.
            asio::post(io_, [this, p = s.shared_from_this()] { sessions_.erase(p); });
        });
        if (sessions_.size() >= listen_.maxClients) {
            ended_.clientsRejected++;
            session->close(protocol::ErrorCode::TooManyClients, fmt::format("server is full ({} clients)", listen_.maxClients));
        } else {
            ended_.clientsAccepted++;
            sessions_.insert(session);
            session->start();
        }
        acceptNext();
    });
}

ServerTotals LightingServer::totals() const {
    ServerTotals t = ended_;
    for (const auto& s : sessions_) {
        t.bytesSent += s->counters().bytesSent;
        t.lightBytesSent += s->counters().lightBytesSent;
        t.updatesSent += s->counters().updatesSent;
        t.bytesReceived += s->counters().bytesReceived;
    }
    return t;
}

size_t LightingServer::sessionMemoryBytes() const {
    size_t bytes = 0;
    for (const auto& s : sessions_) bytes += s->memoryEstimateBytes() + 4 * sizeof(void*);  // + the set node
    return bytes;
}

void LightingServer::lightsChanged() {
    for (const auto& s : sessions_) s->lightsChanged();
}

uint64_t LightingServer::oldestAckedVersion() const {
    uint64_t oldest = state_.version();
    for (const auto& s : sessions_)
        if (s->streaming()) oldest = std::min(oldest, s->ackedVersion());
    return oldest;
}

void LightingServer::stop() {
    stopping_ = true;
    asio::error_code ec;
    acceptor_.close(ec);
    acceptRetry_.cancel();
    auto sessions = sessions_;
    for (const auto& s : sessions) s->close(protocol::ErrorCode::ServerShutdown, "server is shutting down");
}

}  // namespace lw
