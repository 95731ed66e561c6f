// libFuzzer target for the decoder side (DESIGN.md: "a fuzz target covers the decoder"). Feeds the
// bytes to a FrameReader in two chunks, then every decoder (both update layouts) on every frame, and
// every decoder on the raw bytes as a payload. Any crash, sanitizer report or huge allocation is a bug.
// Built with clang++ -fsanitize=fuzzer,address,undefined by tests/protocol/fuzz/CMakeLists.txt and run
// for a bounded time over the committed corpus (fuzz_corpus/) by ctest. With g++, -DLW_FUZZ_MAIN adds a
// main() that replays the files and directories named on the command line (protocol.fuzz_corpus_replay).
// -DLW_FUZZ_CANARY plants a crash on an input the corpus holds (the golden Ack), so the suite can check
// that a crash fails the fuzz test instead of passing unnoticed.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <span>
#include <type_traits>

#include "protocol/frame.h"

namespace {

using namespace lw::protocol;

// Bounds come from the first bytes when there are enough, so position decoding sees odd boxes too.
QuantizationContext contextFrom(std::span<const uint8_t> bytes) {
    QuantizationContext ctx{Bounds{glm::vec3(-100.0f), glm::vec3(100.0f)}};
    if (bytes.size() > 0 && (bytes[0] & 1)) ctx.sceneBounds = Bounds{glm::vec3(0.0f), glm::vec3(0.0f)};
    return ctx;
}

template <class M>
void tryDecode(std::span<const uint8_t> payload, const QuantizationContext& ctx) {
    M message;
    if (decodePayload(payload, message, ctx)) {
#ifdef LW_FUZZ_CANARY
        if constexpr (std::is_same_v<M, Ack>) {
            if (message.version == 42) __builtin_trap();
        }
#endif
        // Whatever decodes must encode again: decoded values are always in range.
        std::vector<uint8_t> again = encodeFrame(message, ctx);
        if (again.empty()) __builtin_trap();
    }
}

// The compact layouts (kCapabilityFieldDeltas) decode through the same structs.
template <class M>
void tryDecodeCompact(std::span<const uint8_t> payload, const QuantizationContext& ctx) {
    M message;
    if (decodePayload(payload, true, message, ctx)) {
        std::vector<uint8_t> again = encodeFrame(message, ctx);
        if (again.empty()) __builtin_trap();
        // Applying any decoded delta to any light gives finite values.
        const LightUpdate& update = [&]() -> const LightUpdate& {
            if constexpr (std::is_same_v<M, LightUpdatePart>) return message.update;
            else return message;
        }();
        for (const auto& d : update.deltas) {
            const lw::Light l = applyDelta(lw::Light{}, d, ctx);
            if (!std::isfinite(l.position.x + l.direction.x + l.intensity.x + l.rangeMeters)) __builtin_trap();
        }
    }
}

void decodeAll(std::span<const uint8_t> payload, const QuantizationContext& ctx) {
    tryDecode<Hello>(payload, ctx);
    tryDecode<Welcome>(payload, ctx);
    tryDecode<ErrorMessage>(payload, ctx);
    tryDecode<Ack>(payload, ctx);
    tryDecode<KeepAlive>(payload, ctx);
    tryDecode<LightUpdate>(payload, ctx);
    tryDecode<LightUpdatePart>(payload, ctx);
    tryDecodeCompact<LightUpdate>(payload, ctx);
    tryDecodeCompact<LightUpdatePart>(payload, ctx);
    (void)checkHelloPreamble(payload);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    const std::span<const uint8_t> bytes(data, size);
    const QuantizationContext ctx = contextFrom(bytes);
    decodeAll(bytes, ctx);

    // Compressed frames too: the reader a zstd-capable client uses.
    FrameReader reader(FrameReaderLimits{kMaxFrameBytes, bytes.size() > 1 && (bytes[1] & 1)});
    const size_t split = size / 2;
    reader.feed(bytes.first(split));
    reader.feed(bytes.subspan(split));
    Frame frame;
    while (reader.next(frame) == FrameReader::Status::Frame) decodeAll(frame.payload, ctx);
    return 0;
}

#ifdef LW_FUZZ_MAIN
#include <algorithm>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <vector>

int main(int argc, char** argv) {
    std::vector<std::filesystem::path> files;
    for (int i = 1; i < argc; ++i) {
        if (std::strcmp(argv[i], "-h") == 0 || std::strcmp(argv[i], "--help") == 0) {
            std::printf("usage: protocol_fuzz_replay FILE|DIR ...\n"
                        "Decodes each file (every regular file of each DIR) as the fuzz target does: a crash or a\n"
                        "sanitizer report names a decoder bug; exit 0 when all decode without one.\n");
            return 0;
        }
        const std::filesystem::path path(argv[i]);
        std::error_code error;
        if (std::filesystem::is_directory(path, error)) {
            for (const auto& entry : std::filesystem::directory_iterator(path))
                if (entry.is_regular_file()) files.push_back(entry.path());
        } else if (std::filesystem::is_regular_file(path, error)) {
            files.push_back(path);
        } else {
            std::fprintf(stderr, "fuzz replay: %s is neither a file nor a directory\n", argv[i]);
            return 2;
        }
    }
    if (files.empty()) {
        std::fprintf(stderr, "fuzz replay: no inputs (name corpus files or directories)\n");
        return 2;
    }
    std::sort(files.begin(), files.end());
    for (const auto& file : files) {
        std::ifstream in(file, std::ios::binary);
        const std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
        LLVMFuzzerTestOneInput(bytes.data(), bytes.size());
    }
    std::printf("fuzz replay: %zu inputs decoded without a crash\n", files.size());
    return 0;
}
#endif
