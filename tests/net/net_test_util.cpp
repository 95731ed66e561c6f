#include "tests/net/net_test_util.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <fstream>

namespace lw::test {

Light gridVpl(uint32_t id, float t) {
    Light l;
    l.id = id;
    l.type = LightType::Vpl;
    const float x = static_cast<float>(id % 64), y = static_cast<float>((id / 64) % 64), z = static_cast<float>(id / 4096 % 64);
    const float phase = 0.01f * static_cast<float>(id);
    // 0.25 m steps in [-8, 8]; the motion radius is 2 cm: a few position codes.
    l.position = glm::vec3(-8.0f) + 0.25f * glm::vec3(x, y, z) + 0.02f * glm::vec3(std::cos(t + phase), std::sin(t + phase), 0.0f);
    l.direction = glm::normalize(glm::vec3(0.1f * static_cast<float>(id % 7), 1.0f, 0.0f));
    l.intensity = glm::vec3(0.5f + 0.001f * static_cast<float>(id % 100), 0.4f, 0.3f);
    l.rangeMeters = 1.0f + 0.01f * static_cast<float>(id % 50);
    return l;
}

std::vector<Light> gridVpls(size_t count, float t) {
    std::vector<Light> out;
    out.reserve(count);
    for (size_t i = 0; i < count; ++i) out.push_back(gridVpl(static_cast<uint32_t>(i), t));
    return out;
}

TestServer::TestServer(std::vector<Light> lights, SessionLimits limits, uint32_t maxClients, protocol::Bounds bounds)
    : work_(asio::make_work_guard(io_)), state_(protocol::QuantizationContext{bounds}) {
    state_.replace(lights);
    welcome_.sceneBounds = bounds;
    welcome_.tickHz = 10;
    welcome_.serverName = "test-server";
    server_ = std::make_unique<LightingServer>(io_, ListenOptions{"127.0.0.1", 0, maxClients}, std::move(limits), state_, welcome_);
    port_ = server_->port();
    thread_ = std::thread([this] { io_.run(); });
}

TestServer::~TestServer() {
    call([this] { server_->stop(); });
    std::this_thread::sleep_for(std::chrono::milliseconds(50));  // let error frames go out
    work_.reset();
    io_.stop();
    thread_.join();
    server_.reset();
}

void TestServer::setLights(const std::vector<Light>& lights) {
    call([&] {
        if (state_.replace(lights)) server_->lightsChanged();
        state_.pruneRemovedBefore(server_->oldestAckedVersion());
    });
}

RawPeer::RawPeer(uint16_t port, int receiveBufferBytes) {
    fd_ = socket(AF_INET, SOCK_STREAM, 0);
    if (receiveBufferBytes > 0) setsockopt(fd_, SOL_SOCKET, SO_RCVBUF, &receiveBufferBytes, sizeof receiveBufferBytes);
    sockaddr_in addr{};
    addr.sin_family = AF_INET;
    addr.sin_port = htons(port);
    addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    if (connect(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) close();
}

RawPeer::~RawPeer() { close(); }

void RawPeer::close() {
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
}

bool RawPeer::sendBytes(const std::vector<uint8_t>& bytes) {
    size_t done = 0;
    while (fd_ >= 0 && done < bytes.size()) {
        const ssize_t n = ::send(fd_, bytes.data() + done, bytes.size() - done, MSG_NOSIGNAL);
        if (n <= 0) return false;
        done += static_cast<size_t>(n);
    }
    return fd_ >= 0;
}

std::optional<protocol::Frame> RawPeer::readFrame(std::chrono::milliseconds timeout) {
    const auto end = std::chrono::steady_clock::now() + timeout;
    protocol::Frame f;
    for (;;) {
        if (reader_.next(f) == protocol::FrameReader::Status::Frame) return f;
        const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(end - std::chrono::steady_clock::now()).count();
        if (fd_ < 0 || left <= 0) return std::nullopt;
        pollfd p{fd_, POLLIN, 0};
        if (poll(&p, 1, static_cast<int>(left)) <= 0) continue;
        uint8_t buf[65536];
        const ssize_t n = recv(fd_, buf, sizeof buf, 0);
        if (n <= 0) return std::nullopt;
        reader_.feed(std::span<const uint8_t>(buf, static_cast<size_t>(n)));
    }
}

protocol::ErrorCode RawPeer::readUntilClosed(std::chrono::milliseconds timeout, bool* closed) {
    const auto end = std::chrono::steady_clock::now() + timeout;
    protocol::ErrorCode code = protocol::ErrorCode::None;
    if (closed) *closed = false;
    while (fd_ >= 0) {
        protocol::Frame f;
        while (reader_.next(f) == protocol::FrameReader::Status::Frame) {
            protocol::ErrorMessage m;
            if (code == protocol::ErrorCode::None && protocol::decode(f, m)) code = m.code;
        }
        const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(end - std::chrono::steady_clock::now()).count();
        if (left <= 0) return code;
        pollfd p{fd_, POLLIN, 0};
        if (poll(&p, 1, static_cast<int>(left)) <= 0) continue;
        uint8_t buf[65536];
        const ssize_t n = recv(fd_, buf, sizeof buf, 0);
        if (n <= 0) {
            if (closed) *closed = true;
            break;
        }
        reader_.feed(std::span<const uint8_t>(buf, static_cast<size_t>(n)));
    }
    protocol::Frame f;
    while (reader_.next(f) == protocol::FrameReader::Status::Frame) {
        protocol::ErrorMessage m;
        if (code == protocol::ErrorCode::None && protocol::decode(f, m)) code = m.code;
    }
    return code;
}

protocol::Hello testHello(uint32_t capabilities) {
    protocol::Hello h;
    h.clientName = "raw-test-peer";
    h.capabilities = capabilities;
    return h;
}

rlim_t raiseDescriptorLimit() {
    rlimit limit{};
    getrlimit(RLIMIT_NOFILE, &limit);
    limit.rlim_cur = limit.rlim_max;
    setrlimit(RLIMIT_NOFILE, &limit);
    getrlimit(RLIMIT_NOFILE, &limit);
    return limit.rlim_cur;
}

long residentKiB(int pid) {
    std::ifstream status("/proc/" + std::to_string(pid) + "/status");
    std::string line;
    while (std::getline(status, line))
        if (line.rfind("VmRSS:", 0) == 0) return std::strtol(line.c_str() + 6, nullptr, 10);
    return -1;
}

}  // namespace lw::test
