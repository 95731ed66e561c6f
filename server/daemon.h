#pragma once
// Detaching from the terminal for `lightwire-server --daemon`: the parent stays until the child
// reports that it listens (or why it could not), so scripts get a real exit status.
#include <string>

namespace lw {

class Daemon {
public:
    // Forks. Returns in the child only (detached, stdio to `logFile`); the parent waits for
    // ready()/failed() and exits with 0 or 1. Call before any thread is started.
    static Daemon detach(const std::string& logFile, const std::string& pidFile);
    Daemon() = default;  // not detached: ready()/failed() do nothing
    void ready(const std::string& message);
    void failed(const std::string& message);

private:
    int pipe_ = -1;
};

}  // namespace lw
