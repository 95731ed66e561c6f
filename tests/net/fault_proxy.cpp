#include "tests/net/fault_proxy.h"

#include <future>

namespace lw::test {

struct FaultProxy::Link : std::enable_shared_from_this<Link> {
    Link(FaultProxy& p, asio::ip::tcp::socket client) : proxy(p), down(std::move(client)), up(p.io_), timer{asio::steady_timer(p.io_), asio::steady_timer(p.io_)} {}

    void start() {
        up.async_connect({asio::ip::make_address("127.0.0.1"), proxy.upstream_}, [self = shared_from_this()](const asio::error_code& ec) {
            if (ec) return self->close();
            self->pump(0);
            self->pump(1);
        });
    }
    // Direction 0: client -> server; 1: server -> client.
    void pump(int dir) {
        asio::ip::tcp::socket& from = dir == 0 ? down : up;
        from.async_read_some(asio::buffer(buffer[dir]), [self = shared_from_this(), dir](const asio::error_code& ec, size_t n) {
            if (ec || self->closed) return self->close();
            self->forward(dir, n);
        });
    }
    void forward(int dir, size_t n) {
        FaultProxy& p = proxy;
        std::uniform_real_distribution<double> u(0.0, 1.0);
        const FaultRates r = p.rates_;
        if (u(p.rng_) < r.dropPerChunk) {
            p.faults_++;
            return close();
        }
        bool closeAfter = false;
        if (u(p.rng_) < r.truncatePerChunk && n > 1) {
            p.faults_++;
            n = std::uniform_int_distribution<size_t>(1, n - 1)(p.rng_);
            closeAfter = true;
        }
        auto delay = std::chrono::milliseconds(0);
        if (u(p.rng_) < r.stallPerChunk) {
            p.faults_++;
            delay = std::chrono::milliseconds(r.stallMillis);
        }
        const uint64_t throttle = p.throttle_;
        if (dir == 1 && throttle > 0) delay += std::chrono::milliseconds(n * 1000 / throttle);
        auto write = [self = shared_from_this(), dir, n, closeAfter] {
            asio::ip::tcp::socket& to = dir == 0 ? self->up : self->down;
            asio::async_write(to, asio::buffer(self->buffer[dir].data(), n), [self, dir, n, closeAfter](const asio::error_code& ec, size_t) {
                if (ec || closeAfter) return self->close();
                if (dir == 1) self->proxy.toClients_ += n;
                self->pump(dir);
            });
        };
        if (delay.count() == 0) return write();
        timer[dir].expires_after(delay);
        timer[dir].async_wait([self = shared_from_this(), write](const asio::error_code& ec) {
            if (ec || self->closed) return self->close();
            write();
        });
    }
    void close() {
        if (closed) return;
        closed = true;
        asio::error_code ignored;
        down.close(ignored);
        up.close(ignored);
        timer[0].cancel();
        timer[1].cancel();
        proxy.links_.erase(shared_from_this());
    }

    FaultProxy& proxy;
    asio::ip::tcp::socket down, up;
    std::array<asio::steady_timer, 2> timer;
    // Small chunks, so a throttled link releases bytes smoothly and truncation cuts inside frames.
    std::array<std::array<uint8_t, 8192>, 2> buffer{};
    bool closed = false;
};

FaultProxy::FaultProxy(uint16_t upstreamPort, uint32_t seed)
    : work_(asio::make_work_guard(io_)), acceptor_(io_, {asio::ip::make_address("127.0.0.1"), 0}), upstream_(upstreamPort), rng_(seed) {
    port_ = acceptor_.local_endpoint().port();
    acceptNext();
    thread_ = std::thread([this] { io_.run(); });
}

FaultProxy::~FaultProxy() {
    dropAll();
    asio::post(io_, [this] {
        asio::error_code ignored;
        acceptor_.close(ignored);
    });
    work_.reset();
    io_.stop();
    thread_.join();
}

void FaultProxy::acceptNext() {
    acceptor_.async_accept([this](const asio::error_code& ec, asio::ip::tcp::socket s) {
        if (ec) return;
        auto link = std::make_shared<Link>(*this, std::move(s));
        links_.insert(link);
        link->start();
        acceptNext();
    });
}

void FaultProxy::setFaults(const FaultRates& rates) {
    std::promise<void> done;
    asio::post(io_, [&] {
        rates_ = rates;
        done.set_value();
    });
    done.get_future().wait();
}

void FaultProxy::dropAll() {
    std::promise<void> done;
    asio::post(io_, [&] {
        auto links = links_;
        for (const auto& l : links) l->close();
        faults_ += links.size();
        done.set_value();
    });
    done.get_future().wait();
}

}  // namespace lw::test
