#pragma once
// Logging to stderr with a level and a component tag: "[lightwire-server] info: listening on ...".
// Every binary sets its tag once; the level comes from --log-level or LIGHTWIRE_LOG.
#include <fmt/format.h>
#include <string>
#include <string_view>

namespace lw::log {

enum class Level { Debug = 0, Info = 1, Warn = 2, Error = 3, Off = 4 };

void setTag(std::string tag);
void setLevel(Level level);
bool parseLevel(std::string_view text, Level& out);
Level level();
void write(Level level, std::string_view message);

template <class... Args>
void debug(fmt::format_string<Args...> fmt, Args&&... args) {
    if (level() <= Level::Debug) write(Level::Debug, fmt::format(fmt, std::forward<Args>(args)...));
}
template <class... Args>
void info(fmt::format_string<Args...> fmt, Args&&... args) {
    if (level() <= Level::Info) write(Level::Info, fmt::format(fmt, std::forward<Args>(args)...));
}
template <class... Args>
void warn(fmt::format_string<Args...> fmt, Args&&... args) {
    if (level() <= Level::Warn) write(Level::Warn, fmt::format(fmt, std::forward<Args>(args)...));
}
template <class... Args>
void error(fmt::format_string<Args...> fmt, Args&&... args) {
    if (level() <= Level::Error) write(Level::Error, fmt::format(fmt, std::forward<Args>(args)...));
}

}  // namespace lw::log
