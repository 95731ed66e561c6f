#pragma once
// Real binaries in tests: a server started on an ephemeral port (it writes the port to a file) and
// clients run to completion. Every wait is bounded, so a hung binary fails the test, not CI.
#include <sys/types.h>

#include <chrono>
#include <filesystem>
#include <string>
#include <vector>

namespace lw::test {

struct RunResult {
    int exitCode = -1;  // -1: killed after the timeout
    std::string output;  // stdout and stderr together
};

// Runs `argv` to completion (or kills it after `timeout`).
RunResult runProcess(const std::vector<std::string>& argv, std::chrono::seconds timeout);

class ServerProcess {
public:
    // Starts the server with `args` plus --port 0 --port-file; waits until it listens.
    explicit ServerProcess(const std::vector<std::string>& args);
    ~ServerProcess();  // SIGTERM, then SIGKILL if it does not stop in 5 s
    ServerProcess(const ServerProcess&) = delete;
    ServerProcess& operator=(const ServerProcess&) = delete;

    uint16_t port() const { return port_; }
    std::string address() const { return "127.0.0.1:" + std::to_string(port_); }
    bool running() const;
    // Stops with SIGTERM and returns the exit status (or -1 if it had to be killed).
    int stop();
    std::string log() const;

private:
    pid_t pid_ = -1;
    uint16_t port_ = 0;
    std::filesystem::path dir_;
    int status_ = -1;
};

std::filesystem::path scratchDir(const std::string& name);

}  // namespace lw::test
