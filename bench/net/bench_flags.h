#pragma once
// The net benches' command lines (net_bench, net_memory): "--flag value" pairs, whole numbers in a
// range, -h / --help. A bad or unknown flag names itself and nothing runs.
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

namespace lw::bench {

class BenchFlags {
public:
    // --help prints `about` (what the tool does), `usage` (the synopsis) and `flags` (a line per flag).
    BenchFlags(const char* tool, const char* about, const char* usage, const char* flags)
        : tool_(tool), about_(about), usage_(usage), flagLines_(flags) {}

    void text(const char* flag, std::string& out) { flags_.push_back({flag, &out, nullptr, 0, 0}); }
    void number(const char* flag, unsigned long long& out, unsigned long long lo, unsigned long long hi) {
        flags_.push_back({flag, nullptr, &out, lo, hi});
    }

    // -1 to go on; else the exit code: 0 after --help, 2 after a bad argument (said on stderr).
    int parse(int argc, char** argv) const {
        for (int i = 1; i < argc; ++i) {
            const std::string flag = argv[i];
            if (flag == "-h" || flag == "--help") {
                std::printf("%s\n\n%s\n%s", about_, usage_, flagLines_);
                return 0;
            }
            const char* value = i + 1 < argc ? argv[++i] : nullptr;
            if (!take(flag, value)) {
                std::fprintf(stderr, "%s: bad argument '%s%s%s' (--help lists them)\n%s", tool_, flag.c_str(), value ? " " : "",
                             value ? value : "", usage_);
                return 2;
            }
        }
        return -1;
    }

private:
    struct Flag {
        std::string name;
        std::string* text;
        unsigned long long* number;
        unsigned long long lo, hi;
    };
    bool take(const std::string& flag, const char* value) const {
        for (const Flag& f : flags_) {
            if (f.name != flag || value == nullptr) continue;
            if (f.text != nullptr) {
                *f.text = value;
                return true;
            }
            char* end = nullptr;
            const unsigned long long x = std::strtoull(value, &end, 10);
            if (end == value || *end != '\0' || value[0] == '-' || x < f.lo || x > f.hi) return false;
            *f.number = x;
            return true;
        }
        return false;
    }

    const char* tool_;
    const char* about_;
    const char* usage_;
    const char* flagLines_;
    std::vector<Flag> flags_;
};

}  // namespace lw::bench
