#include "tests/net/load_clients.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cmath>
#include <future>
#include <sstream>

#include "protocol/frame.h"

namespace lw::test {

struct LoadClients::Client : std::enable_shared_from_this<Client> {
    Client(LoadClients& o, uint32_t caps) : owner(o), socket(o.io_), timer(o.io_), capabilities(caps),
        reader(protocol::FrameReaderLimits{protocol::kMaxFrameBytes, (caps & protocol::kCapabilityZstd) != 0}) {}

    void start(uint16_t port) {
        socket.async_connect({asio::ip::make_address("127.0.0.1"), port}, [self = shared_from_this()](const asio::error_code& ec) {
            if (ec) return self->fail();
            protocol::Hello h;
            h.capabilities = self->capabilities;
            h.clientName = "load";
            self->send(protocol::encodeFrame(h));
            self->read();
            self->keepAlive();
        });
    }
    void keepAlive() {
        timer.expires_after(std::chrono::seconds(1));
        timer.async_wait([self = shared_from_this()](const asio::error_code& ec) {
            if (ec || !self->socket.is_open()) return;
            self->send(protocol::encodeFrame(protocol::KeepAlive{0}));
            self->keepAlive();
        });
    }
    void send(std::vector<uint8_t> bytes) {
        writes.push_back(std::move(bytes));
        if (writes.size() == 1) writeNext();
    }
    void writeNext() {
        asio::async_write(socket, asio::buffer(writes.front()), [self = shared_from_this()](const asio::error_code& ec, size_t) {
            if (ec) return;
            self->writes.erase(self->writes.begin());
            if (!self->writes.empty()) self->writeNext();
        });
    }
    void read() {
        socket.async_read_some(asio::buffer(buffer), [self = shared_from_this()](const asio::error_code& ec, size_t n) {
            if (ec) return self->fail();
            self->owner.bytes_ += n;
            self->reader.feed(std::span<const uint8_t>(self->buffer.data(), n));
            protocol::Frame f;
            for (;;) {
                const auto st = self->reader.next(f);
                if (st == protocol::FrameReader::Status::NeedMore) break;
                if (st == protocol::FrameReader::Status::Error || !self->handle(f)) return self->fail();
            }
            self->read();
        });
    }
    bool handle(const protocol::Frame& f) {
        switch (f.type) {
            case protocol::MessageType::Welcome: {
                protocol::Welcome w;
                if (!protocol::decode(f, w)) return false;
                ctx.sceneBounds = w.sceneBounds;
                owner.streaming_++;
                return true;
            }
            case protocol::MessageType::LightUpdate:
            case protocol::MessageType::LightUpdateCompact: {
                protocol::LightUpdate u;
                if (!protocol::decode(f, u, ctx)) return false;
                if (u.baseVersion != 0 && u.baseVersion != version.load()) return false;
                if (u.baseVersion == 0) lights = 0;
                for (const auto& d : u.deltas) {
                    if (d.mask & protocol::FieldRemoved) lights--;
                    else if (u.baseVersion == 0 || (d.mask & protocol::FieldType)) lights++;  // new lights carry every field
                }
                version = u.version;
                send(protocol::encodeFrame(protocol::Ack{u.version}));
                return true;
            }
            case protocol::MessageType::KeepAlive: return true;
            default: return false;
        }
    }
    void fail() {
        if (failed) return;
        failed = true;
        owner.failures_++;
        asio::error_code ignored;
        socket.close(ignored);
        timer.cancel();
    }

    LoadClients& owner;
    asio::ip::tcp::socket socket;
    asio::steady_timer timer;
    uint32_t capabilities;
    protocol::FrameReader reader;
    protocol::QuantizationContext ctx;
    std::array<uint8_t, 16384> buffer{};
    std::vector<std::vector<uint8_t>> writes;
    std::atomic<uint64_t> version{0};
    std::atomic<int64_t> lights{0};
    bool failed = false;
};

LoadClients::LoadClients(uint16_t port, size_t count, uint32_t capabilities) : work_(asio::make_work_guard(io_)) {
    for (size_t i = 0; i < count; ++i) {
        clients_.push_back(std::make_shared<Client>(*this, capabilities));
        clients_.back()->start(port);
    }
    thread_ = std::thread([this] { io_.run(); });
}

LoadClients::~LoadClients() { stop(); }

void LoadClients::stop() {
    if (!thread_.joinable()) return;
    std::promise<void> done;
    asio::post(io_, [&] {
        for (auto& c : clients_) {
            asio::error_code ignored;
            c->failed = true;
            c->socket.close(ignored);
            c->timer.cancel();
        }
        done.set_value();
    });
    done.get_future().wait();
    work_.reset();
    io_.stop();
    thread_.join();
}

size_t LoadClients::convergedTo(uint64_t version, size_t lights) {
    size_t n = 0;
    for (const auto& c : clients_) n += c->version == version && c->lights == static_cast<int64_t>(lights);
    return n;
}

std::string httpGet(uint16_t port, const std::string& path) {
    const int fd = socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in addr{};
    addr.sin_family = AF_INET;
    addr.sin_port = htons(port);
    addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    std::string out;
    if (connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) == 0) {
        const std::string req = "GET " + path + " HTTP/1.1\r\nHost: 127.0.0.1\r\nUser-Agent: lightwire-test\r\n\r\n";
        ::send(fd, req.data(), req.size(), MSG_NOSIGNAL);
        char buf[4096];
        for (;;) {
            pollfd p{fd, POLLIN, 0};
            if (poll(&p, 1, 5000) <= 0) break;
            const ssize_t n = recv(fd, buf, sizeof buf, 0);
            if (n <= 0) break;
            out.append(buf, static_cast<size_t>(n));
        }
    }
    close(fd);
    return out;
}

double prometheusValue(const std::string& body, const std::string& name) {
    std::istringstream in(body);
    std::string line;
    while (std::getline(in, line))
        if (line.rfind(name + " ", 0) == 0) return std::strtod(line.c_str() + name.size() + 1, nullptr);
    return NAN;
}

}  // namespace lw::test
