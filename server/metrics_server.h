#pragma once
// /metrics in the Prometheus text exposition format (version 0.0.4) on its own port, loopback by
// default: a scraper must not share the clients' port, and the numbers are for operators only.
// Plain HTTP/1.1 GET with one response per connection ("Connection: close"), on the server's io thread.
// Each connection is bounded: 8 KiB of request head and 5 s to send it, so a slow or hostile scraper
// costs one small buffer for a short time.
#include <cstdint>
#include <functional>
#include <string>

#include <asio.hpp>

namespace lw {

class MetricsServer {
public:
    using Render = std::function<std::string()>;  // the body, Prometheus text format
    // Throws std::system_error naming the address when it cannot listen.
    MetricsServer(asio::io_context& io, const std::string& bindAddress, uint16_t port, Render render);
    uint16_t port() const { return port_; }
    void stop();

private:
    void acceptNext();

    asio::io_context& io_;
    asio::ip::tcp::acceptor acceptor_;
    Render render_;
    uint16_t port_ = 0;
};

// One line of a metric family: "# HELP", "# TYPE" and the sample.
std::string prometheusMetric(const std::string& name, const char* type, const std::string& help, double value);

}  // namespace lw
