#include "shared/cluster_assign.h"

#include <algorithm>
#include <barrier>
#include <thread>

#include "shared/log.h"

namespace lw {
namespace {

float importance(const Light& l) { return std::max({l.intensity.r, l.intensity.g, l.intensity.b}); }

}  // namespace

ClusterAssigner::ClusterAssigner(unsigned threads) {
    threads_ = threads != 0 ? threads : std::max(1u, std::thread::hardware_concurrency());
}

// Pass 1 (per worker, over its share of the lights): the runs of clusters each light reaches, appended
// to the worker's scratch, and a per-cluster count. Then one prefix sum over clusters and workers gives each
// worker its write cursor per cluster, so pass 2 scatters without atomics and the order inside a cluster
// is ascending light number whatever the thread count.
template <class Workers, class Traverse>
static void runPasses(unsigned workerCount, std::span<const Light> lights, uint32_t clusterCount, const std::vector<uint32_t>& globals,
                      Workers& workers, ClusterLists& out, Traverse&& traverse) {
    const size_t n = lights.size();
    const size_t per = (n + workerCount - 1) / std::max(1u, workerCount);
    out.ranges.resize(clusterCount);
    out.globalCount = static_cast<uint32_t>(globals.size());
    auto prefix = [&]() noexcept {
        uint64_t running = globals.size();
        for (uint32_t cl = 0; cl < clusterCount; ++cl) {
            const uint64_t begin = running;
            for (unsigned w = 0; w < workerCount; ++w) {
                const uint32_t count = workers[w].counts[cl];
                workers[w].counts[cl] = static_cast<uint32_t>(running);
                running += count;
            }
            out.ranges[cl] = ClusterRange{static_cast<uint32_t>(begin), static_cast<uint32_t>(running - begin)};
        }
        out.indices.resize(running);
        std::copy(globals.begin(), globals.end(), out.indices.begin());
    };
    auto work = [&](unsigned w, auto& sync) {
        auto& wk = workers[w];
        const size_t b = std::min(n, w * per), e = std::min(n, b + per);
        wk.spans.clear();
        wk.lightEnds.clear();
        // Counted as a difference array (+1 where a run starts, -1 past its end): O(1) per run instead of
        // per pair, then one running sum over the clusters. Unsigned wrap-around cancels exactly.
        wk.counts.assign(clusterCount + 1u, 0u);
        uint32_t* counts = wk.counts.data();
        for (size_t i = b; i < e; ++i) {
            traverse(lights[i], [&](uint32_t first, uint32_t count) {
                wk.spans.push_back(first);
                wk.spans.push_back(count);
                ++counts[first];
                --counts[first + count];
            });
            wk.lightEnds.push_back(static_cast<uint32_t>(wk.spans.size()));
        }
        uint32_t running = 0;
        for (uint32_t cl = 0; cl < clusterCount; ++cl) {
            running += counts[cl];
            counts[cl] = running;
        }
        sync();
        uint32_t* indices = out.indices.data();
        const uint32_t* spans = wk.spans.data();
        uint32_t at = 0;
        for (size_t i = b; i < e; ++i) {
            const uint32_t end = wk.lightEnds[i - b];
            const uint32_t light = static_cast<uint32_t>(i);
            for (; at < end; at += 2) {
                uint32_t* cursor = counts + spans[at];
                const uint32_t runLength = spans[at + 1];
                for (uint32_t k = 0; k < runLength; ++k) indices[cursor[k]++] = light;
            }
        }
    };
    if (workerCount <= 1) {
        work(0, prefix);
        return;
    }
    std::barrier barrier(static_cast<std::ptrdiff_t>(workerCount), prefix);
    auto sync = [&] { barrier.arrive_and_wait(); };
    std::vector<std::jthread> pool;
    pool.reserve(workerCount - 1);
    for (unsigned w = 1; w < workerCount; ++w) pool.emplace_back([&, w] { work(w, sync); });
    work(0, sync);
}


void ClusterAssigner::assign(const ClusterGrid& grid, const glm::mat4& viewFromWorld, std::span<const Light> lights, ClusterLists& out) {
    stats_ = AssignStats{};
    globals_.clear();
    for (size_t i = 0; i < lights.size(); ++i)
        if (lights[i].type == LightType::Directional) globals_.push_back(static_cast<uint32_t>(i));
    unsigned workerCount = lights.size() >= parallelThreshold_ ? threads_ : 1u;
    workerCount = static_cast<unsigned>(std::clamp<size_t>(std::min<size_t>(workerCount, lights.size() / 256 + 1), 1, 256));
    if (workers_.size() < workerCount) workers_.resize(workerCount);
    auto traverse = [&grid, &viewFromWorld](const Light& l, auto&& visit) {
        if (l.type == LightType::Directional) return;
        forEachClusterSpan(grid, toViewLight(l, viewFromWorld), visit);
    };
    runPasses(workerCount, lights, grid.clusterCount(), globals_, workers_, out, traverse);
    stats_.threads = workerCount;
    finishLists(lights, out, workerCount);
}

void ClusterAssigner::assignTiles(const ClusterGrid& grid, const std::vector<float>& tileDepthMin, const std::vector<float>& tileDepthMax,
                                  const glm::mat4& viewFromWorld, std::span<const Light> lights, ClusterLists& out) {
    stats_ = AssignStats{};
    globals_.clear();
    for (size_t i = 0; i < lights.size(); ++i)
        if (lights[i].type == LightType::Directional) globals_.push_back(static_cast<uint32_t>(i));
    if (workers_.empty()) workers_.resize(1);
    const Cascade& k = grid.cascades().front();
    const ClusterView& view = grid.view();
    const float tanX = grid.tanHalfX(), tanY = grid.tanHalfY();
    auto traverse = [&](const Light& l, auto&& visit) {
            if (l.type == LightType::Directional) return;
            const ViewLight v = toViewLight(l, viewFromWorld);
            const float d = -v.sphereCenter.z;
            const float r = detail::inflatedRadius(v.sphereRadius, d);
            if (!(r > 0.0f) || d + r < view.nearMeters || d - r > view.farMeters) return;
            const float z0 = std::max(d - r, view.nearMeters), z1 = std::min(d + r, view.farMeters);
            const glm::vec3 c = v.sphereCenter;
            const float tpx = 0.5f * static_cast<float>(view.width) / static_cast<float>(k.tilePx);
            const float tpy = 0.5f * static_cast<float>(view.height) / static_cast<float>(k.tilePx);
            const int tx0 = std::max(0, static_cast<int>(std::floor((std::min((c.x - r) / z0, (c.x - r) / z1) / tanX + 1.0f) * tpx)));
            const int tx1 = std::min(k.tilesX - 1, static_cast<int>(std::floor((std::max((c.x + r) / z0, (c.x + r) / z1) / tanX + 1.0f) * tpx)));
            const int ty0 = std::max(0, static_cast<int>(std::floor((std::min((c.y - r) / z0, (c.y - r) / z1) / tanY + 1.0f) * tpy)));
            const int ty1 = std::min(k.tilesY - 1, static_cast<int>(std::floor((std::max((c.y + r) / z0, (c.y + r) / z1) / tanY + 1.0f) * tpy)));
            ViewLight inflated = v;
            inflated.sphereRadius = r;
            inflated.range = detail::inflatedRadius(v.range, d);
            for (int ty = ty0; ty <= ty1; ++ty) {
                for (int tx = tx0; tx <= tx1; ++tx) {
                    const uint32_t t = static_cast<uint32_t>(ty * k.tilesX + tx);
                    const float a = std::max(tileDepthMin[t], z0), b = std::min(tileDepthMax[t], z1);
                    if (a > b) continue;  // empty tile, or the light's depth range misses the tile's
                    // The tile's box between its sample depths (Figure 11a's orange volume).
                    const float x0 = grid.tileEdgeNdcX(0, tx) * tanX, x1 = grid.tileEdgeNdcX(0, tx + 1) * tanX;
                    const float y0 = grid.tileEdgeNdcY(0, ty) * tanY, y1 = grid.tileEdgeNdcY(0, ty + 1) * tanY;
                    const float d0 = tileDepthMin[t], d1 = tileDepthMax[t];
                    ViewBox box;
                    box.min = glm::vec3(std::min(x0 * d0, x0 * d1), std::min(y0 * d0, y0 * d1), -d1);
                    box.max = glm::vec3(std::max(x1 * d0, x1 * d1), std::max(y1 * d0, y1 * d1), -d0);
                    if (lightOverlapsBox(inflated, box)) visit(t, 1u);
                }
            }
    };
    runPasses(1u, lights, grid.clusterCount(), globals_, workers_, out, traverse);
    stats_.threads = 1;
    finishLists(lights, out, 1);
}

void ClusterAssigner::finishLists(std::span<const Light> lights, ClusterLists& out, unsigned workerCount) {
    stats_.pairs = out.indices.size() - out.globalCount;
    uint32_t inView = out.globalCount;
    for (unsigned w = 0; w < workerCount; ++w) {
        uint32_t prev = 0;
        for (uint32_t end : workers_[w].lightEnds) {
            inView += end > prev;
            prev = end;
        }
    }
    stats_.lightsInView = inView;
    if (out.indices.size() > indexCapacity_) dropToCapacity(lights, out);
    size_t bytes = globals_.capacity() * sizeof(uint32_t) + out.ranges.capacity() * sizeof(ClusterRange) + out.indices.capacity() * sizeof(uint32_t);
    for (const auto& w : workers_) bytes += (w.spans.capacity() + w.lightEnds.capacity() + w.counts.capacity()) * sizeof(uint32_t);
    stats_.cpuBytes = bytes;
}

void ClusterAssigner::dropToCapacity(std::span<const Light> lights, ClusterLists& out) {
    const uint64_t globals = out.globalCount;
    const uint64_t budget = indexCapacity_ > globals ? indexCapacity_ - globals : 0;
    const uint64_t pairs = out.indices.size() - globals;
    const double keepFraction = pairs > 0 ? static_cast<double>(budget) / static_cast<double>(pairs) : 1.0;
    std::vector<uint32_t> kept;
    kept.reserve(std::min<uint64_t>(indexCapacity_, out.indices.size()));
    kept.insert(kept.end(), out.indices.begin(), out.indices.begin() + static_cast<ptrdiff_t>(std::min(globals, indexCapacity_)));
    for (ClusterRange& r : out.ranges) {
        const uint32_t keep = std::min<uint32_t>(r.count, static_cast<uint32_t>(std::floor(r.count * keepFraction)));
        auto first = out.indices.begin() + r.offset;
        auto last = first + r.count;
        if (keep < r.count) {
            // The cluster keeps its brightest lights; the dimmest are what the eye misses least.
            std::nth_element(first, first + keep, last, [&](uint32_t a, uint32_t b) { return importance(lights[a]) > importance(lights[b]); });
            std::sort(first, first + keep);
        }
        const uint32_t offset = static_cast<uint32_t>(kept.size());
        kept.insert(kept.end(), first, first + keep);
        r = ClusterRange{offset, keep};
    }
    stats_.droppedPairs = out.indices.size() - kept.size();
    out.indices.swap(kept);
    if (!warnedDrop_) {
        warnedDrop_ = true;
        log::warn("cluster light lists need {} entries but the GPU holds {}: dropping the {} dimmest light-cluster pairs "
                  "({:.1f} %), shading is approximate (logged once)",
                  pairs + globals, indexCapacity_, stats_.droppedPairs, 100.0 * static_cast<double>(stats_.droppedPairs) / static_cast<double>(pairs));
    }
}

}  // namespace lw
