#include "server/session.h"

#include <fmt/format.h>

#include "server/light_state.h"
#include "shared/log.h"

namespace lw {
namespace {

// Compares in time that depends on the lengths only, so the token cannot be guessed byte by byte.
bool constantTimeEqual(const std::string& a, const std::string& b) {
    unsigned char diff = static_cast<unsigned char>(a.size() != b.size());
    const size_t n = std::max(a.size(), b.size());
    for (size_t i = 0; i < n; ++i) {
        const unsigned char x = i < a.size() ? static_cast<unsigned char>(a[i]) : 0;
        const unsigned char y = i < b.size() ? static_cast<unsigned char>(b[i]) : 0;
        diff |= static_cast<unsigned char>(x ^ y);
    }
    return diff == 0;
}

std::string describePeer(const asio::ip::tcp::socket& socket) {
    asio::error_code ec;
    const auto ep = socket.remote_endpoint(ec);
    return ec ? std::string("unknown peer") : fmt::format("{}:{}", ep.address().to_string(), ep.port());
}

}  // namespace

Session::Session(asio::ip::tcp::socket socket, const LightState& state, const protocol::Welcome& welcome, SessionLimits limits,
                 ClosedCallback onClosed)
    : socket_(std::move(socket)),
      timer_(socket_.get_executor()),
      state_(state),
      welcome_(welcome),
      limits_(std::move(limits)),
      onClosed_(std::move(onClosed)),
      peer_(describePeer(socket_)) {
    asio::error_code ec;
    socket_.set_option(asio::ip::tcp::no_delay(true), ec);
}

void Session::start() {
    // A peer that connects and says nothing is closed after the handshake timeout.
    timer_.expires_after(limits_.handshakeTimeout);
    timer_.async_wait([self = shared_from_this()](const asio::error_code& ec) {
        if (!ec && self->phase_ == Phase::AwaitHello) self->close(protocol::ErrorCode::MalformedFrame, "no handshake in time");
    });
    readMore();
}

void Session::readMore() {
    if (phase_ == Phase::Closed) return;
    socket_.async_read_some(asio::buffer(readBuffer_), [self = shared_from_this()](const asio::error_code& ec, size_t n) {
        if (ec) {
            self->shutdown(ec == asio::error::eof ? "disconnected" : fmt::format("read failed: {}", ec.message()));
            return;
        }
        self->reader_.feed(std::span<const uint8_t>(self->readBuffer_.data(), n));
        protocol::Frame frame;
        for (;;) {
            const auto status = self->reader_.next(frame);
            if (status == protocol::FrameReader::Status::NeedMore) break;
            if (status == protocol::FrameReader::Status::Error) {
                self->close(self->reader_.error(), self->reader_.errorText());
                return;
            }
            self->handleFrame(frame);
            if (self->phase_ == Phase::Closed || self->closeAfterWrite_) return;
        }
        self->readMore();
    });
}

void Session::handleFrame(const protocol::Frame& frame) {
    const auto& q = state_.quantization();
    if (phase_ == Phase::AwaitHello) {
        if (frame.type != protocol::MessageType::Hello) return close(protocol::ErrorCode::MalformedFrame, "expected a Hello frame first");
        // Magic and version first: their layout never changes, so a client of another version is told
        // "version mismatch" rather than "malformed".
        if (const auto code = protocol::checkHelloPreamble(frame.payload); code != protocol::ErrorCode::None) {
            if (code == protocol::ErrorCode::VersionMismatch)
                return close(code, fmt::format("client speaks another protocol version; this server speaks {}", protocol::kProtocolVersion));
            return close(code, code == protocol::ErrorCode::BadMagic ? "not a lightwire client (bad magic)" : "malformed Hello");
        }
        protocol::Hello hello;
        if (!protocol::decode(frame, hello, q)) return close(protocol::ErrorCode::MalformedFrame, "malformed Hello");
        handleHello(hello);
        return;
    }
    switch (frame.type) {
        case protocol::MessageType::Ack: {
            protocol::Ack ack;
            if (!protocol::decode(frame, ack, q)) return close(protocol::ErrorCode::MalformedFrame, "malformed Ack");
            if (!updateInFlight_ || ack.version != inFlightVersion_)
                return close(protocol::ErrorCode::MalformedFrame, fmt::format("Ack of version {} that was never sent", ack.version));
            ackedVersion_ = ack.version;
            updateInFlight_ = false;
            maybeSendUpdate();
            return;
        }
        case protocol::MessageType::KeepAlive: {
            protocol::KeepAlive ka;
            if (!protocol::decode(frame, ka, q)) return close(protocol::ErrorCode::MalformedFrame, "malformed KeepAlive");
            return;
        }
        default: close(protocol::ErrorCode::MalformedFrame, fmt::format("unexpected frame type {}", static_cast<int>(frame.type)));
    }
}

void Session::handleHello(const protocol::Hello& hello) {
    if (hello.magic != protocol::kMagic) return close(protocol::ErrorCode::BadMagic, "not a lightwire client (bad magic)");
    if (hello.version != protocol::kProtocolVersion)
        return close(protocol::ErrorCode::VersionMismatch,
                     fmt::format("client speaks protocol version {}, this server speaks {}", hello.version, protocol::kProtocolVersion));
    if (!limits_.authToken.empty() && !constantTimeEqual(hello.authToken, limits_.authToken))
        return close(protocol::ErrorCode::Unauthorized, "wrong or missing auth token");
    clientName_ = hello.clientName;
    phase_ = Phase::Streaming;
    log::info("{} ({}) connected", peer_, clientName_.empty() ? "unnamed" : clientName_);
    send(welcome_);
    maybeSendUpdate();
    armKeepAlive();
}

void Session::lightsChanged() {
    if (phase_ == Phase::Streaming) maybeSendUpdate();
}

void Session::maybeSendUpdate() {
    // One update in flight at a time; everything that changes meanwhile is coalesced into the next.
    if (updateInFlight_ || state_.version() <= ackedVersion_) return;
    const protocol::LightUpdate update = state_.changesSince(ackedVersion_);
    inFlightVersion_ = update.version;
    updateInFlight_ = true;
    counters_.updatesSent++;
    counters_.lightsSent += update.deltas.size();
    send(update);
}

template <class M>
void Session::send(const M& message) {
    auto bytes = protocol::encodeFrame(message, state_.quantization());
    queuedBytes_ += bytes.size();
    if (queuedBytes_ > limits_.maxQueuedBytes) {
        shutdown(fmt::format("dropped: {} bytes queued, more than the {} allowed (client too slow)", queuedBytes_, limits_.maxQueuedBytes));
        return;
    }
    writeQueue_.push_back(std::move(bytes));
    lastSend_ = std::chrono::steady_clock::now();
    writeMore();
}

void Session::writeMore() {
    if (writing_ || writeQueue_.empty() || phase_ == Phase::Closed) return;
    writing_ = true;
    asio::async_write(socket_, asio::buffer(writeQueue_.front()), [self = shared_from_this()](const asio::error_code& ec, size_t n) {
        self->writing_ = false;
        if (ec) {
            self->shutdown(fmt::format("write failed: {}", ec.message()));
            return;
        }
        self->counters_.bytesSent += n;
        self->queuedBytes_ -= self->writeQueue_.front().size();
        self->writeQueue_.pop_front();
        if (self->writeQueue_.empty() && self->closeAfterWrite_) {
            self->shutdown("closed after error");
            return;
        }
        self->writeMore();
    });
}

void Session::armKeepAlive() {
    timer_.expires_after(limits_.keepAlive);
    timer_.async_wait([self = shared_from_this()](const asio::error_code& ec) {
        if (ec || self->phase_ != Phase::Streaming) return;
        if (std::chrono::steady_clock::now() - self->lastSend_ >= self->limits_.keepAlive) {
            const auto micros = std::chrono::duration_cast<std::chrono::microseconds>(std::chrono::system_clock::now().time_since_epoch());
            self->send(protocol::KeepAlive{static_cast<uint64_t>(micros.count())});
        }
        self->armKeepAlive();
    });
}

void Session::close(protocol::ErrorCode code, const std::string& reason) {
    if (phase_ == Phase::Closed || closeAfterWrite_) return;
    log::warn("{}: closing: {} ({})", peer_, reason, protocol::toString(code));
    send(protocol::ErrorMessage{code, reason.substr(0, 512)});
    closeAfterWrite_ = true;
    // Reads stop here; the socket closes once the error frame is out (or the write fails).
    if (!writing_ && writeQueue_.empty()) shutdown(reason);
}

void Session::shutdown(const std::string& reason) {
    if (phase_ == Phase::Closed) return;
    phase_ = Phase::Closed;
    asio::error_code ec;
    timer_.cancel();
    socket_.shutdown(asio::ip::tcp::socket::shutdown_both, ec);
    socket_.close(ec);
    if (onClosed_) onClosed_(*this, reason);
}

}  // namespace lw
