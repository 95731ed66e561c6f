// Encode/decode cost of a 4096-VPL LightUpdate snapshot (DESIGN.md, "Protocol") and its size per light.
// Suggested target: protocol_bench, linking lightwire_protocol benchmark::benchmark_main.
#include <benchmark/benchmark.h>

#include <random>

#include "protocol/frame.h"

namespace {

using namespace lw::protocol;

const QuantizationContext kCtx{Bounds{glm::vec3(-50.0f, -5.0f, -50.0f), glm::vec3(50.0f, 20.0f, 50.0f)}};

LightUpdate vplSnapshot(size_t count) {
    std::mt19937 rng(4096);
    std::uniform_real_distribution<float> unit(0.0f, 1.0f);
    std::normal_distribution<float> normal(0.0f, 1.0f);
    LightUpdate update;
    update.baseVersion = 0;
    update.version = 1;
    update.deltas.reserve(count);
    for (uint32_t id = 0; id < count; ++id) {
        lw::Light vpl;
        vpl.id = id;
        vpl.type = lw::LightType::Vpl;
        vpl.position = glm::mix(kCtx.sceneBounds.min, kCtx.sceneBounds.max, glm::vec3(unit(rng), unit(rng), unit(rng)));
        vpl.direction = glm::normalize(glm::vec3(normal(rng), normal(rng), normal(rng)) + glm::vec3(0.0f, 0.0f, 1e-3f));
        vpl.intensity = glm::vec3(unit(rng), unit(rng), unit(rng)) * 0.05f;
        vpl.rangeMeters = 0.5f + 10.0f * unit(rng);
        update.deltas.push_back(LightDelta{id, fieldsUsedBy(lw::LightType::Vpl), vpl});
    }
    return update;
}

void BM_EncodeVplSnapshot(benchmark::State& state) {
    const LightUpdate update = vplSnapshot(static_cast<size_t>(state.range(0)));
    std::vector<uint8_t> out;
    for (auto _ : state) {
        out.clear();
        benchmark::DoNotOptimize(appendFrame(out, update, kCtx));
        benchmark::ClobberMemory();
    }
    state.SetItemsProcessed(state.iterations() * state.range(0));
    state.SetBytesProcessed(static_cast<int64_t>(state.iterations() * out.size()));
    state.counters["frame_bytes"] = static_cast<double>(out.size());
    state.counters["bytes_per_light"] = static_cast<double>(out.size() - kFrameHeaderBytes) / static_cast<double>(state.range(0));
}
BENCHMARK(BM_EncodeVplSnapshot)->Arg(4096);

void BM_DecodeVplSnapshot(benchmark::State& state) {
    const std::vector<uint8_t> frame = encodeFrame(vplSnapshot(static_cast<size_t>(state.range(0))), kCtx);
    const std::span<const uint8_t> payload = std::span(frame).subspan(kFrameHeaderBytes);
    LightUpdate decoded;
    for (auto _ : state) {
        if (!decodePayload(payload, decoded, kCtx)) state.SkipWithError("decode failed");
        benchmark::DoNotOptimize(decoded.deltas.data());
    }
    state.SetItemsProcessed(state.iterations() * state.range(0));
    state.SetBytesProcessed(static_cast<int64_t>(state.iterations() * frame.size()));
    state.counters["bytes_per_light"] = static_cast<double>(payload.size()) / static_cast<double>(state.range(0));
}
BENCHMARK(BM_DecodeVplSnapshot)->Arg(4096);

void BM_FrameReaderVplSnapshot(benchmark::State& state) {
    const std::vector<uint8_t> frame = encodeFrame(vplSnapshot(4096), kCtx);
    for (auto _ : state) {
        FrameReader reader;
        // 16 KiB chunks, like socket reads.
        for (size_t at = 0; at < frame.size(); at += 16384) {
            reader.feed(std::span(frame).subspan(at, std::min<size_t>(16384, frame.size() - at)));
        }
        Frame f;
        benchmark::DoNotOptimize(reader.next(f));
    }
    state.SetBytesProcessed(static_cast<int64_t>(state.iterations() * frame.size()));
}
BENCHMARK(BM_FrameReaderVplSnapshot);

}  // namespace
