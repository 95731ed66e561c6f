#include "tests/integration/process.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <fstream>
#include <sstream>
#include <stdexcept>
#include <thread>

namespace lw::test {
namespace {

pid_t spawn(const std::vector<std::string>& argv, const std::filesystem::path& outputFile) {
    const pid_t pid = fork();
    if (pid == 0) {
        const int fd = open(outputFile.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
        if (fd >= 0) {
            dup2(fd, STDOUT_FILENO);
            dup2(fd, STDERR_FILENO);
        }
        std::vector<char*> args;
        for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
        args.push_back(nullptr);
        execv(args[0], args.data());
        _exit(127);
    }
    return pid;
}

// Waits up to `timeout` for `pid`; returns its exit code, or -1 after killing it.
int waitFor(pid_t pid, std::chrono::milliseconds timeout) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    int status = 0;
    while (std::chrono::steady_clock::now() < deadline) {
        const pid_t r = waitpid(pid, &status, WNOHANG);
        if (r == pid) return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    kill(pid, SIGKILL);
    waitpid(pid, &status, 0);
    return -1;
}

std::string slurp(const std::filesystem::path& p) {
    std::ifstream in(p);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
}

}  // namespace

std::filesystem::path scratchDir(const std::string& name) {
    auto dir = std::filesystem::temp_directory_path() / ("lightwire_test_" + std::to_string(getpid()) + "_" + name);
    std::filesystem::create_directories(dir);
    return dir;
}

RunResult runProcess(const std::vector<std::string>& argv, std::chrono::seconds timeout) {
    const auto dir = scratchDir("run");
    const auto out = dir / ("out_" + std::to_string(std::chrono::steady_clock::now().time_since_epoch().count()));
    const pid_t pid = spawn(argv, out);
    RunResult r;
    r.exitCode = waitFor(pid, timeout);
    r.output = slurp(out);
    std::filesystem::remove(out);
    return r;
}

ServerProcess::ServerProcess(const std::vector<std::string>& args) {
    dir_ = scratchDir("server_" + std::to_string(reinterpret_cast<uintptr_t>(this)));
    std::vector<std::string> argv = args;
    argv.insert(argv.end(), {"--port", "0", "--port-file", (dir_ / "port").string()});
    pid_ = spawn(argv, dir_ / "log");
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
    while (std::chrono::steady_clock::now() < deadline) {
        std::ifstream in(dir_ / "port");
        unsigned port = 0;
        if (in >> port && port > 0) {
            port_ = static_cast<uint16_t>(port);
            return;
        }
        int status = 0;
        if (waitpid(pid_, &status, WNOHANG) == pid_) {
            pid_ = -1;
            throw std::runtime_error("server exited before listening:\n" + log());
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    throw std::runtime_error("server did not listen within 60 s:\n" + log());
}

bool ServerProcess::running() const {
    if (pid_ <= 0) return false;
    // WNOWAIT: look without reaping, so stop() still collects the exit status.
    siginfo_t info{};
    return waitid(P_PID, static_cast<id_t>(pid_), &info, WEXITED | WNOHANG | WNOWAIT) == 0 && info.si_pid == 0;
}

int ServerProcess::stop() {
    if (pid_ <= 0) return status_;
    kill(pid_, SIGTERM);
    status_ = waitFor(pid_, std::chrono::seconds(5));
    pid_ = -1;
    return status_;
}

std::string ServerProcess::log() const { return slurp(dir_ / "log"); }

ServerProcess::~ServerProcess() {
    stop();
    std::error_code ec;
    std::filesystem::remove_all(dir_, ec);
}

}  // namespace lw::test
