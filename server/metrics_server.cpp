#include "server/metrics_server.h"

#include <memory>

#include <fmt/format.h>

#include "shared/log.h"

namespace lw {
namespace {

constexpr size_t kMaxRequestHeadBytes = 8192;
constexpr auto kRequestTimeout = std::chrono::seconds(5);

struct HttpConnection : std::enable_shared_from_this<HttpConnection> {
    HttpConnection(asio::ip::tcp::socket s, const MetricsServer::Render& r) : socket(std::move(s)), timer(socket.get_executor()), render(r) {}

    void start() {
        timer.expires_after(kRequestTimeout);
        timer.async_wait([self = shared_from_this()](const asio::error_code& ec) {
            if (!ec) self->socket.close();
        });
        asio::async_read_until(socket, asio::dynamic_buffer(request, kMaxRequestHeadBytes), "\r\n\r\n",
                               [self = shared_from_this()](const asio::error_code& ec, size_t) { self->respond(ec); });
    }

    void respond(const asio::error_code& ec) {
        if (ec == asio::error::operation_aborted) return;
        std::string status = "200 OK", body;
        if (ec) {
            status = ec == asio::error::not_found ? "431 Request Header Fields Too Large" : "400 Bad Request";
        } else if (request.rfind("GET /metrics ", 0) == 0 || request.rfind("GET /metrics?", 0) == 0) {
            body = render();
        } else if (request.rfind("GET ", 0) == 0) {
            status = "404 Not Found";
            body = "only /metrics is served here\n";
        } else {
            status = "405 Method Not Allowed";
        }
        if (ec && ec != asio::error::not_found) {
            socket.close();  // the peer went away before finishing its request
            return;
        }
        response = fmt::format("HTTP/1.1 {}\r\nContent-Type: text/plain; version=0.0.4; charset=utf-8\r\nContent-Length: {}\r\n"
                               "Connection: close\r\n\r\n{}",
                               status, body.size(), body);
        asio::async_write(socket, asio::buffer(response), [self = shared_from_this()](const asio::error_code&, size_t) {
            asio::error_code ignored;
            self->socket.shutdown(asio::ip::tcp::socket::shutdown_both, ignored);
            self->socket.close(ignored);
            self->timer.cancel();
        });
    }

    asio::ip::tcp::socket socket;
    asio::steady_timer timer;
    const MetricsServer::Render& render;
    std::string request;
    std::string response;
};

}  // namespace

std::string prometheusMetric(const std::string& name, const char* type, const std::string& help, double value) {
    return fmt::format("# HELP {} {}\n# TYPE {} {}\n{} {}\n", name, help, name, type, name, value);
}

MetricsServer::MetricsServer(asio::io_context& io, const std::string& bindAddress, uint16_t port, Render render)
    : io_(io), acceptor_(io), render_(std::move(render)) {
    asio::error_code ec;
    const auto address = asio::ip::make_address(bindAddress, ec);
    if (ec) throw std::system_error(ec, fmt::format("--metrics-bind {}: not an IP address", bindAddress));
    const asio::ip::tcp::endpoint endpoint(address, port);
    acceptor_.open(endpoint.protocol());
    acceptor_.set_option(asio::ip::tcp::acceptor::reuse_address(true));
    acceptor_.bind(endpoint, ec);
    if (ec) throw std::system_error(ec, fmt::format("cannot listen for /metrics on {}:{}", bindAddress, port));
    acceptor_.listen();
    port_ = acceptor_.local_endpoint().port();
    acceptNext();
}

void MetricsServer::acceptNext() {
    acceptor_.async_accept([this](const asio::error_code& ec, asio::ip::tcp::socket socket) {
        if (ec == asio::error::operation_aborted || !acceptor_.is_open()) return;
        if (!ec) std::make_shared<HttpConnection>(std::move(socket), render_)->start();
        else log::warn("metrics accept failed: {}", ec.message());
        acceptNext();
    });
}

void MetricsServer::stop() {
    asio::error_code ec;
    acceptor_.close(ec);
}

}  // namespace lw
