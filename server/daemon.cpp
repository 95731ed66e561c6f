#include "server/daemon.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <string>

namespace lw {

Daemon Daemon::detach(const std::string& logFile, const std::string& pidFile) {
    int fds[2];
    if (pipe(fds) != 0) {
        std::fprintf(stderr, "lightwire-server: --daemon: pipe failed: %s\n", std::strerror(errno));
        std::exit(1);
    }
    const pid_t pid = fork();
    if (pid < 0) {
        std::fprintf(stderr, "lightwire-server: --daemon: fork failed: %s\n", std::strerror(errno));
        std::exit(1);
    }
    if (pid > 0) {
        close(fds[1]);
        std::string message;
        char buf[256];
        ssize_t n;
        while ((n = read(fds[0], buf, sizeof buf)) > 0) message.append(buf, static_cast<size_t>(n));
        const bool ok = message.rfind("ok ", 0) == 0;
        if (message.empty()) message = "   daemon exited before it was ready; see " + logFile;
        std::fprintf(ok ? stdout : stderr, ok ? "%s\n" : "lightwire-server: %s\n", message.c_str() + 3);
        std::exit(ok ? 0 : 1);
    }
    close(fds[0]);
    setsid();
    Daemon d;
    d.pipe_ = fds[1];
    // A log or pid file that cannot be written fails the start (the parent prints why): a daemon whose
    // output goes nowhere, or that its scripts cannot find, is not running as asked.
    const int log = open(logFile.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
    if (log < 0) {
        d.failed("--log-file " + logFile + ": " + std::strerror(errno));
        std::_Exit(1);
    }
    const int devnull = open("/dev/null", O_RDONLY);
    if (devnull >= 0) dup2(devnull, STDIN_FILENO);
    dup2(log, STDOUT_FILENO);
    dup2(log, STDERR_FILENO);
    if (!pidFile.empty()) {
        std::ofstream pidOut(pidFile);
        pidOut << getpid() << "\n";
        if (!pidOut.flush()) {
            d.failed("--pid-file " + pidFile + ": cannot write it");
            std::_Exit(1);
        }
    }
    return d;
}

void Daemon::ready(const std::string& message) {
    if (pipe_ < 0) return;
    const std::string line = "ok " + message;
    [[maybe_unused]] auto n = write(pipe_, line.data(), line.size());
    close(pipe_);
    pipe_ = -1;
}

void Daemon::failed(const std::string& message) {
    if (pipe_ < 0) return;
    const std::string line = "no " + message;
    [[maybe_unused]] auto n = write(pipe_, line.data(), line.size());
    close(pipe_);
    pipe_ = -1;
}

}  // namespace lw
