// The whole pipeline with the real binaries: lightwire-server on an ephemeral port, the headless
// lightwire-client against it, assertions on the image it writes. Every assertion compares images
// rendered with and without the server's indirect light, so none can pass with the server or the
// light transport switched off (the client must also report that the server's lights arrived).
#include <sys/socket.h>
#include <netinet/in.h>
#include <arpa/inet.h>
#include <unistd.h>

#include <cstdio>
#include <thread>

#include <gtest/gtest.h>

#include "protocol/frame.h"
#include "shared/image.h"
#include "tests/integration/process.h"

namespace lw {
namespace {

using test::RunResult;
using test::ServerProcess;

constexpr int kWidth = 160;
constexpr int kHeight = 120;

Image renderCornell(const ServerProcess& server, const std::string& name) {
    const auto out = test::scratchDir("images") / (name + ".pfm");
    const RunResult r = test::runProcess({LW_CLIENT_BIN, "--headless", "--scene", "cornell", "--server", server.address(), "--width",
                                          std::to_string(kWidth), "--height", std::to_string(kHeight), "--out",
                                          (out.parent_path() / (name + ".png")).string(), "--linear-out", out.string(), "--require-server",
                                          "--wait", "30"},
                                         std::chrono::seconds(120));
    EXPECT_EQ(r.exitCode, 0) << r.output;
    EXPECT_NE(r.output.find("link streaming"), std::string::npos) << r.output;
    Image image;
    std::string error;
    EXPECT_TRUE(readPfm(out, image, error)) << error;
    return image;
}

// Regions of the default Cornell view (camera at z = 3.9 looking down -z, 40 degree field of view).
glm::vec3 ceiling(const Image& i) { return i.mean(0.38f, 0.06f, 0.62f, 0.17f); }
glm::vec3 floorNearRedWall(const Image& i) { return i.mean(0.25f, 0.88f, 0.30f, 0.96f); }
glm::vec3 floorNearGreenWall(const Image& i) { return i.mean(0.71f, 0.90f, 0.76f, 0.97f); }
float redOverGreen(const glm::vec3& c) { return c.r / std::max(c.g, 1e-9f); }

class Pipeline : public ::testing::Test {
protected:
    static void SetUpTestSuite() {
        ServerProcess withVpls({LW_SERVER_BIN, "--scene", "cornell", "--vpls", "1024"});
        indirect_ = new Image(renderCornell(withVpls, "indirect"));
        ServerProcess directOnly({LW_SERVER_BIN, "--scene", "cornell", "--vpls", "0"});
        direct_ = new Image(renderCornell(directOnly, "direct"));
    }
    static void TearDownTestSuite() {
        delete indirect_;
        delete direct_;
    }
    static Image* indirect_;
    static Image* direct_;
};
Image* Pipeline::indirect_ = nullptr;
Image* Pipeline::direct_ = nullptr;

TEST_F(Pipeline, CeilingIsLitOnlyByTheServersIndirectLight) {
    ASSERT_EQ(indirect_->width, kWidth);
    const glm::vec3 lit = ceiling(*indirect_), dark = ceiling(*direct_);
    // The key light is a downward spot with a cone under 90 degrees: no direct light reaches the
    // ceiling, so without VPLs it is black and with them it is clearly lit.
    EXPECT_LT(dark.g, 1e-4f) << "direct-only ceiling " << dark.r << " " << dark.g << " " << dark.b;
    EXPECT_GT(lit.g, 0.01f) << "ceiling with VPLs " << lit.r << " " << lit.g << " " << lit.b;
    EXPECT_GT(lit.g, 20.0f * (dark.g + 1e-5f));
    std::printf("ceiling radiance: %.4f with VPLs, %.6f without\n", lit.g, dark.g);
}

TEST_F(Pipeline, WallsBleedColourOntoTheFloor) {
    // White floor under white light: neutral without indirect light...
    EXPECT_NEAR(redOverGreen(floorNearRedWall(*direct_)), 1.0f, 0.02f);
    EXPECT_NEAR(redOverGreen(floorNearGreenWall(*direct_)), 1.0f, 0.02f);
    // ...while the light the server added is reddish beside the red wall and greenish beside the
    // green one (the two sides differ by more than 2x in red/green).
    const float redSide = redOverGreen(floorNearRedWall(*indirect_) - floorNearRedWall(*direct_));
    const float greenSide = redOverGreen(floorNearGreenWall(*indirect_) - floorNearGreenWall(*direct_));
    EXPECT_GT(redSide, 1.2f);
    EXPECT_LT(greenSide, 1.0f / 1.2f);
    EXPECT_GT(redSide, 2.0f * greenSide) << "red side " << redSide << ", green side " << greenSide;
    std::printf("red/green of the indirect light on the floor: %.2f beside the red wall, %.2f beside the green wall\n", redSide, greenSide);
    // The lit image really is tinted, not just the difference.
    EXPECT_GT(redOverGreen(floorNearRedWall(*indirect_)), 1.03f * redOverGreen(floorNearGreenWall(*indirect_)));
}

TEST_F(Pipeline, IndirectLightOnlyAddsLight) {
    // VPLs add energy everywhere; nowhere may the image get darker or hold NaN/Inf.
    for (size_t i = 0; i < indirect_->pixels.size(); ++i) {
        const glm::vec3 a = indirect_->pixels[i], b = direct_->pixels[i];
        ASSERT_TRUE(std::isfinite(a.r) && std::isfinite(a.g) && std::isfinite(a.b)) << "pixel " << i;
        ASSERT_GE(a.g + 1e-5f, b.g) << "pixel " << i;
    }
}

int connectTo(uint16_t port) {
    const int fd = socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in addr{};
    addr.sin_family = AF_INET;
    addr.sin_port = htons(port);
    addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    if (connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) {
        close(fd);
        return -1;
    }
    timeval tv{5, 0};
    setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
    return fd;
}

// Reads frames until the server closes; returns the first Error frame's code, if any.
protocol::ErrorCode readUntilClosed(int fd) {
    protocol::FrameReader reader;
    uint8_t buf[4096];
    protocol::ErrorCode code = protocol::ErrorCode::None;
    for (;;) {
        const ssize_t n = recv(fd, buf, sizeof buf, 0);
        if (n <= 0) break;
        reader.feed(std::span<const uint8_t>(buf, static_cast<size_t>(n)));
        protocol::Frame f;
        while (reader.next(f) == protocol::FrameReader::Status::Frame) {
            protocol::ErrorMessage m;
            if (code == protocol::ErrorCode::None && protocol::decode(f, m)) code = m.code;
        }
    }
    return code;
}

TEST(PipelineFaults, GarbageAndWrongVersionsCloseOnlyThatConnection) {
    ServerProcess server({LW_SERVER_BIN, "--scene", "cornell", "--vpls", "64"});
    // A peer speaking another protocol entirely.
    int fd = connectTo(server.port());
    ASSERT_GE(fd, 0);
    const std::string http = "GET / HTTP/1.1\r\nHost: x\r\n\r\n";
    ASSERT_EQ(send(fd, http.data(), http.size(), 0), static_cast<ssize_t>(http.size()));
    EXPECT_NE(readUntilClosed(fd), protocol::ErrorCode::None);
    close(fd);

    // A lightwire client of a future version is told so.
    protocol::Hello hello;
    hello.version = protocol::kProtocolVersion + 1;
    const auto bytes = protocol::encodeFrame(hello);
    fd = connectTo(server.port());
    ASSERT_GE(fd, 0);
    ASSERT_EQ(send(fd, bytes.data(), bytes.size(), 0), static_cast<ssize_t>(bytes.size()));
    EXPECT_EQ(readUntilClosed(fd), protocol::ErrorCode::VersionMismatch);
    close(fd);

    // A client that connects and vanishes mid-frame.
    fd = connectTo(server.port());
    ASSERT_GE(fd, 0);
    ASSERT_EQ(send(fd, bytes.data(), 3, 0), 3);
    close(fd);

    // Nobody else noticed: a real client still gets its lights.
    ASSERT_TRUE(server.running());
    const RunResult r = test::runProcess({LW_CLIENT_BIN, "--headless", "--scene", "cornell", "--server", server.address(), "--width", "32",
                                          "--height", "24", "--out", (test::scratchDir("faults") / "after.png").string(), "--require-server"},
                                         std::chrono::seconds(60));
    EXPECT_EQ(r.exitCode, 0) << r.output;
    EXPECT_EQ(server.stop(), 0) << server.log();
    EXPECT_NE(server.log().find("version"), std::string::npos) << server.log();
}

TEST(PipelineFaults, ClientWithoutServerSaysWhichPeerFailed) {
    // A port nobody listens on: bind one, learn its number, close it.
    int fd = socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in addr{};
    addr.sin_family = AF_INET;
    addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    ASSERT_EQ(bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr), 0);
    socklen_t len = sizeof addr;
    getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len);
    const std::string peer = "127.0.0.1:" + std::to_string(ntohs(addr.sin_port));
    close(fd);
    const RunResult r = test::runProcess({LW_CLIENT_BIN, "--headless", "--scene", "cornell", "--server", peer, "--width", "16", "--height",
                                          "16", "--out", (test::scratchDir("noserver") / "x.png").string(), "--require-server", "--wait", "1"},
                                         std::chrono::seconds(60));
    EXPECT_EQ(r.exitCode, 3) << r.output;
    EXPECT_NE(r.output.find(peer), std::string::npos) << r.output;
}

// The other side of a version mismatch: a server of a newer version answers the client's Hello
// with a Welcome of its own version, and the client stops with a message naming both versions.
TEST(PipelineFaults, ClientNamesTheServersProtocolVersion) {
    const int listener = socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in addr{};
    addr.sin_family = AF_INET;
    addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    ASSERT_EQ(bind(listener, reinterpret_cast<sockaddr*>(&addr), sizeof addr), 0);
    ASSERT_EQ(listen(listener, 1), 0);
    socklen_t len = sizeof addr;
    getsockname(listener, reinterpret_cast<sockaddr*>(&addr), &len);
    const std::string peer = "127.0.0.1:" + std::to_string(ntohs(addr.sin_port));
    std::thread fakeServer([listener] {
        const int fd = accept(listener, nullptr, nullptr);
        if (fd < 0) return;
        protocol::Welcome w;
        w.version = protocol::kProtocolVersion + 1;
        w.sceneBounds = {glm::vec3(-1.0f), glm::vec3(1.0f)};
        const auto bytes = protocol::encodeFrame(w);
        [[maybe_unused]] auto sent = send(fd, bytes.data(), bytes.size(), 0);
        char buf[256];
        timeval tv{10, 0};
        setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
        while (recv(fd, buf, sizeof buf, 0) > 0) {
        }
        close(fd);
    });
    const RunResult r = test::runProcess({LW_CLIENT_BIN, "--headless", "--scene", "cornell", "--server", peer, "--width", "16", "--height",
                                          "16", "--out", (test::scratchDir("newer") / "x.png").string(), "--require-server", "--wait", "10"},
                                         std::chrono::seconds(60));
    fakeServer.join();
    close(listener);
    EXPECT_EQ(r.exitCode, 3) << r.output;
    const std::string expected = "speaks protocol version " + std::to_string(protocol::kProtocolVersion + 1);
    EXPECT_NE(r.output.find(expected), std::string::npos) << r.output;
}

TEST(PipelineFaults, BadFlagsAndFilesAreNamed) {
    RunResult r = test::runProcess({LW_SERVER_BIN, "--scene", "/nonexistent/scene.gltf", "--port", "0"}, std::chrono::seconds(30));
    EXPECT_EQ(r.exitCode, 2) << r.output;
    EXPECT_NE(r.output.find("/nonexistent/scene.gltf"), std::string::npos) << r.output;
    r = test::runProcess({LW_SERVER_BIN, "--vpls", "-5"}, std::chrono::seconds(30));
    EXPECT_NE(r.exitCode, 0);
    EXPECT_NE(r.output.find("--vpls"), std::string::npos) << r.output;
    // Past a TCP port's 16 bits: the range, not a failed conversion.
    r = test::runProcess({LW_SERVER_BIN, "--port", "99999"}, std::chrono::seconds(30));
    EXPECT_NE(r.exitCode, 0);
    EXPECT_NE(r.output.find("--port: Value 99999 not in range 0 to 65535"), std::string::npos) << r.output;
    r = test::runProcess({LW_CLIENT_BIN, "--server", "localhost"}, std::chrono::seconds(30));
    EXPECT_EQ(r.exitCode, 2) << r.output;
    EXPECT_NE(r.output.find("--server"), std::string::npos) << r.output;
}

// Files a script relies on to find or stop the server: one that cannot be written fails the start and
// names flag and file, in the foreground and as a daemon (whose parent prints why), instead of a server
// listening on a port nobody learns.
TEST(PipelineFaults, UnwritablePortPidAndLogFilesFailTheStart) {
    const std::string nowhere = "/nonexistent/lightwire-dir/file";
    const std::string log = (test::scratchDir("daemon") / "server.log").string();
    struct Case {
        std::string flag;  // the one given `nowhere`
        std::vector<std::string> more;
    };
    const std::vector<Case> cases = {
        {"--port-file", {}},
        {"--metrics-port-file", {"--metrics-port", "0"}},
        {"--log-file", {"--daemon"}},
        {"--pid-file", {"--daemon", "--log-file", log}},
    };
    for (const Case& c : cases) {
        std::vector<std::string> argv{LW_SERVER_BIN, "--scene", "cornell", "--vpls", "16", "--tick-hz", "0", "--port", "0", c.flag, nowhere};
        argv.insert(argv.end(), c.more.begin(), c.more.end());
        const RunResult r = test::runProcess(argv, std::chrono::seconds(30));
        EXPECT_EQ(r.exitCode, 1) << c.flag << ": " << r.output;
        EXPECT_NE(r.output.find(c.flag + " " + nowhere), std::string::npos) << c.flag << ": " << r.output;
    }
}

}  // namespace
}  // namespace lw
