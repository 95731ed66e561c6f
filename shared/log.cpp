#include "shared/log.h"

#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <mutex>

namespace lw::log {
namespace {

std::string& tagStorage() {
    static std::string tag = "lightwire";
    return tag;
}
std::atomic<Level>& levelStorage() {
    static std::atomic<Level> current = [] {
        Level fromEnv = Level::Info;
        if (const char* env = std::getenv("LIGHTWIRE_LOG")) parseLevel(env, fromEnv);
        return fromEnv;
    }();
    return current;
}
std::mutex& writeMutex() {
    static std::mutex m;
    return m;
}
const char* name(Level level) {
    switch (level) {
        case Level::Debug: return "debug";
        case Level::Info: return "info";
        case Level::Warn: return "warning";
        case Level::Error: return "error";
        case Level::Off: break;
    }
    return "";
}

}  // namespace

void setTag(std::string tag) { tagStorage() = std::move(tag); }
void setLevel(Level level) { levelStorage() = level; }
Level level() { return levelStorage(); }

bool parseLevel(std::string_view text, Level& out) {
    if (text == "debug") out = Level::Debug;
    else if (text == "info") out = Level::Info;
    else if (text == "warn" || text == "warning") out = Level::Warn;
    else if (text == "error") out = Level::Error;
    else if (text == "off") out = Level::Off;
    else return false;
    return true;
}

void write(Level level, std::string_view message) {
    // One fprintf per line under a lock so lines from the network thread never interleave.
    std::lock_guard lock(writeMutex());
    std::fprintf(stderr, "[%s] %s: %.*s\n", tagStorage().c_str(), name(level), static_cast<int>(message.size()),
                 message.data());
    std::fflush(stderr);
}

}  // namespace lw::log
