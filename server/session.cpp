#include "server/session.h"

#include <algorithm>

#include <fmt/format.h>

#include "shared/log.h"

namespace lw {
namespace {

std::string describePeer(const asio::ip::tcp::socket& socket) {
    asio::error_code ec;
    const auto ep = socket.remote_endpoint(ec);
    return ec ? std::string("unknown peer") : fmt::format("{}:{}", ep.address().to_string(), ep.port());
}

// A write hands the kernel at most this much at once, so a stalled reader shows up as a write that
// makes no progress rather than as one 4 MiB write that may take any time.
constexpr size_t kWriteChunkBytes = 64u << 10;

}  // namespace

bool constantTimeEqual(std::string_view a, std::string_view b) {
    // Every byte of the longer string is visited and folded into `diff`; no early exit.
    volatile unsigned char diff = static_cast<unsigned char>(a.size() != b.size());
    const size_t n = std::max(a.size(), b.size());
    for (size_t i = 0; i < n; ++i) {
        const unsigned char x = i < a.size() ? static_cast<unsigned char>(a[i]) : 0;
        const unsigned char y = i < b.size() ? static_cast<unsigned char>(b[i]) : 0;
        diff = static_cast<unsigned char>(diff | (x ^ y));
    }
    return diff == 0;
}

Session::Session(asio::ip::tcp::socket socket, const LightState& state, const protocol::Welcome& welcome, const SessionLimits& limits,
                 ClosedCallback onClosed)
    : socket_(std::move(socket)),
      timer_(socket_.get_executor()),
      paceTimer_(socket_.get_executor()),
      state_(state),
      welcome_(welcome),
      limits_(limits),
      onClosed_(std::move(onClosed)),
      peer_(describePeer(socket_)),
      reader_(protocol::FrameReaderLimits{limits.maxClientFrameBytes, false}),
      frameTokens_(limits.frameBurst) {
    asio::error_code ec;
    socket_.set_option(asio::ip::tcp::no_delay(true), ec);
    if (limits.socketSendBufferBytes > 0) socket_.set_option(asio::socket_base::send_buffer_size(limits.socketSendBufferBytes), ec);
}

size_t Session::memoryEstimateBytes() const {
    size_t bytes = sizeof(Session) + peer_.capacity() + clientName_.capacity() + reader_.partialCapacity() +
                   (held_.capacity() + sending_.capacity()) * sizeof(uint32_t) + queuedPrivateBytes_;
    bytes += writeQueue_.size() * sizeof(Pending) + 512;  // deque blocks; shared frames are counted once, in LightState
    return bytes;
}

void Session::start() {
    const auto now = Clock::now();
    lastReceive_ = lastTokenTime_ = lastWriteProgress_ = now;
    // A peer that connects and says nothing is closed after the handshake timeout.
    timer_.expires_after(limits_.handshakeTimeout);
    timer_.async_wait([self = shared_from_this()](const asio::error_code& ec) {
        if (!ec && self->phase_ == Phase::AwaitHello) self->close(protocol::ErrorCode::Timeout, "no handshake in time");
    });
    readMore();
}

void Session::readMore() {
    if (phase_ == Phase::Closed || closeAfterWrite_) return;
    socket_.async_read_some(asio::buffer(readBuffer_), [self = shared_from_this()](const asio::error_code& ec, size_t n) {
        if (self->phase_ == Phase::Closed) return;
        if (ec) {
            self->shutdown(ec == asio::error::eof ? "disconnected" : fmt::format("read failed: {}", ec.message()));
            return;
        }
        const auto now = Clock::now();
        self->lastReceive_ = now;
        self->counters_.bytesReceived += n;
        self->reader_.feed(std::span<const uint8_t>(self->readBuffer_.data(), n));
        protocol::Frame frame;
        for (;;) {
            const auto status = self->reader_.next(frame);
            if (status == protocol::FrameReader::Status::NeedMore) break;
            if (status == protocol::FrameReader::Status::Error) {
                self->close(self->reader_.error(), self->reader_.errorText());
                return;
            }
            // Token bucket: a client sends an Ack per update and a keep-alive per second; a flood of
            // frames costs us parsing time, so past the burst it is cut off.
            const double elapsed = std::chrono::duration<double>(now - self->lastTokenTime_).count();
            self->lastTokenTime_ = now;
            self->frameTokens_ = std::min(self->limits_.frameBurst, self->frameTokens_ + elapsed * self->limits_.maxFramesPerSecond);
            if (self->frameTokens_ < 1.0) {
                self->close(protocol::ErrorCode::RateLimited,
                            fmt::format("more than {:.0f} frames per second (burst {:.0f})", self->limits_.maxFramesPerSecond, self->limits_.frameBurst));
                return;
            }
            self->frameTokens_ -= 1.0;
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
            if (lightBudget_) held_.swap(sending_), sending_ = {};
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
    encoding_ = encodingFor(hello.capabilities);
    lightBudget_ = hello.lightBudget;
    bandwidth_ = hello.bandwidthBytesPerSecond;
    phase_ = Phase::Streaming;
    log::info("{} ({}) connected{}{}", peer_, clientName_.empty() ? "unnamed" : clientName_,
              lightBudget_ ? fmt::format(", budget {} lights", lightBudget_) : "",
              bandwidth_ ? fmt::format(", {} bytes/s", bandwidth_) : "");
    send(welcome_);
    maybeSendUpdate();
    armWatchdog();
}

void Session::lightsChanged() {
    if (phase_ == Phase::Streaming) maybeSendUpdate();
}

void Session::maybeSendUpdate() {
    // One update in flight at a time; everything that changes meanwhile is coalesced into the next.
    if (phase_ != Phase::Streaming || closeAfterWrite_ || updateInFlight_ || state_.version() <= ackedVersion_) return;
    const auto now = Clock::now();
    if (bandwidth_ && now < nextUpdateAllowed_) {
        // Paced (Hello.bandwidthBytesPerSecond): wait, and the next update coalesces what changes meanwhile.
        if (!paceArmed_) {
            paceArmed_ = true;
            paceTimer_.expires_at(nextUpdateAllowed_);
            paceTimer_.async_wait([self = shared_from_this()](const asio::error_code& ec) {
                self->paceArmed_ = false;
                if (!ec) self->maybeSendUpdate();
            });
        }
        return;
    }
    std::shared_ptr<const EncodedUpdate> update;
    if (lightBudget_) {
        // A small client gets the lights that matter most now; which those are may change each
        // version, so it is the one kind of client whose held set the session tracks (held_).
        sending_ = state_.mostImportant(lightBudget_);
        update = state_.encode(state_.changesForSubset(ackedVersion_, held_, sending_, encoding_.positionDelta, encoding_.fieldDeltas), encoding_);
    } else {
        update = state_.encodedChangesSince(ackedVersion_, encoding_);
    }
    if (!update) {
        close(protocol::ErrorCode::Internal, fmt::format("the update to version {} exceeds one frame and the client cannot take parts "
                                                         "(no kCapabilityMultipart)",
                                                         state_.version()));
        return;
    }
    inFlightVersion_ = update->version;
    updateInFlight_ = true;
    counters_.updatesSent++;
    counters_.lightsSent += update->deltaCount;
    if (bandwidth_) {
        nextUpdateAllowed_ = now + std::chrono::duration_cast<Clock::duration>(
                                       std::chrono::duration<double>(static_cast<double>(update->bytes) / bandwidth_));
    }
    for (const auto& frame : update->frames) enqueue(frame, true);
}

template <class M>
void Session::send(const M& message) {
    enqueue(std::make_shared<const std::vector<uint8_t>>(protocol::encodeFrame(message, state_.quantization())), false);
}

void Session::enqueue(std::shared_ptr<const std::vector<uint8_t>> frame, bool light) {
    if (phase_ == Phase::Closed) return;
    if (!light) {
        queuedPrivateBytes_ += frame->size();
        if (queuedPrivateBytes_ > limits_.maxQueuedBytes) {
            shutdown(fmt::format("dropped: {} bytes of small frames queued, more than the {} allowed (client too slow)", queuedPrivateBytes_,
                                 limits_.maxQueuedBytes));
            return;
        }
    }
    if (!writing_ && writeQueue_.empty()) lastWriteProgress_ = Clock::now();
    writeQueue_.push_back(Pending{std::move(frame), light});
    lastSend_ = Clock::now();
    writeMore();
}

void Session::writeMore() {
    if (writing_ || writeQueue_.empty() || phase_ == Phase::Closed) return;
    writing_ = true;
    const auto& front = *writeQueue_.front().bytes;
    const size_t n = std::min(kWriteChunkBytes, front.size() - writeOffset_);
    asio::async_write(socket_, asio::buffer(front.data() + writeOffset_, n), [self = shared_from_this()](const asio::error_code& ec, size_t written) {
        self->writing_ = false;
        if (self->phase_ == Phase::Closed) return;
        if (ec) {
            self->shutdown(fmt::format("write failed: {}", ec.message()));
            return;
        }
        self->lastWriteProgress_ = Clock::now();
        self->counters_.bytesSent += written;
        const Pending& p = self->writeQueue_.front();
        if (p.light) self->counters_.lightBytesSent += written;
        self->writeOffset_ += written;
        if (self->writeOffset_ == p.bytes->size()) {
            if (!p.light) self->queuedPrivateBytes_ -= p.bytes->size();
            self->writeQueue_.pop_front();
            self->writeOffset_ = 0;
        }
        if (self->writeQueue_.empty() && self->closeAfterWrite_) {
            self->shutdown("closed after error");
            return;
        }
        self->writeMore();
    });
}

void Session::armWatchdog() {
    // One timer per session does keep-alives and both liveness checks; it fires every keep-alive period.
    timer_.expires_after(limits_.keepAlive);
    timer_.async_wait([self = shared_from_this()](const asio::error_code& ec) {
        if (ec || self->phase_ != Phase::Streaming) return;
        const auto now = Clock::now();
        if (!self->closeAfterWrite_ && now - self->lastReceive_ >= self->limits_.idleTimeout) {
            self->close(protocol::ErrorCode::Timeout,
                        fmt::format("nothing received for {} ms (half-open connection?)",
                                    std::chrono::duration_cast<std::chrono::milliseconds>(now - self->lastReceive_).count()));
            return;
        }
        if (!self->writeQueue_.empty() && now - self->lastWriteProgress_ >= self->limits_.stallTimeout) {
            // The client does not read: its socket buffers are full. Nothing more is queued (updates
            // coalesce), and the error frame could not get through either, so just close.
            self->shutdown(fmt::format("dropped ({}): no write progress for {} ms with {} frames pending; client too slow",
                                       protocol::toString(protocol::ErrorCode::SlowClient),
                                       std::chrono::duration_cast<std::chrono::milliseconds>(now - self->lastWriteProgress_).count(),
                                       self->writeQueue_.size()));
            return;
        }
        if (!self->closeAfterWrite_ && now - self->lastSend_ >= self->limits_.keepAlive) {
            const auto micros = std::chrono::duration_cast<std::chrono::microseconds>(std::chrono::system_clock::now().time_since_epoch());
            self->send(protocol::KeepAlive{static_cast<uint64_t>(micros.count())});
        }
        self->armWatchdog();
    });
}

void Session::close(protocol::ErrorCode code, const std::string& reason) {
    if (phase_ == Phase::Closed || closeAfterWrite_) return;
    log::warn("{}: closing: {} ({})", peer_, reason, protocol::toString(code));
    closeAfterWrite_ = true;
    // Reads stop here; the socket closes once the error frame is out (or the write fails, or stalls:
    // the watchdog still runs while frames are pending).
    enqueue(std::make_shared<const std::vector<uint8_t>>(
                protocol::encodeFrame(protocol::ErrorMessage{code, reason.substr(0, protocol::kMaxErrorTextLength)})),
            false);
    if (phase_ != Phase::Closed && !writing_ && writeQueue_.empty()) shutdown(reason);
    if (phase_ == Phase::AwaitHello) {
        // No watchdog runs before the handshake; bound the wait for the error frame here.
        timer_.expires_after(limits_.stallTimeout);
        timer_.async_wait([self = shared_from_this(), reason](const asio::error_code& ec) {
            if (!ec) self->shutdown(reason + " (error frame not delivered)");
        });
    }
    // While streaming, the watchdog keeps checking for a stall until the error frame is out.
}

void Session::shutdown(const std::string& reason) {
    if (phase_ == Phase::Closed) return;
    phase_ = Phase::Closed;
    asio::error_code ec;
    timer_.cancel();
    paceTimer_.cancel();
    socket_.shutdown(asio::ip::tcp::socket::shutdown_both, ec);
    socket_.close(ec);
    writeQueue_.clear();
    if (onClosed_) onClosed_(*this, reason);
}

}  // namespace lw
