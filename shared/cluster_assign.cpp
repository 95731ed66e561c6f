#include "shared/cluster_assign.h"

#include "shared/cluster_assign_avx2.h"

#include <algorithm>
#include <array>
#include <barrier>
#include <cstdlib>
#include <thread>
#include <utility>

#include "shared/log.h"
#include "shared/worker_pool.h"

namespace lw {

bool clusterSimdSupported() {
#if LW_CLUSTER_AVX2
    // libgcc's check covers the OS side too (XGETBV: the AVX state is saved on context switches). The
    // first call runs in a static initialiser, possibly before libgcc's own: initialise it here.
    __builtin_cpu_init();
    return __builtin_cpu_supports("avx2");
#else
    return false;
#endif
}

namespace {
bool gClusterSimd = clusterSimdSupported() && std::getenv("LIGHTWIRE_NO_SIMD") == nullptr;
}

bool clusterSimdEnabled() { return gClusterSimd; }

bool setClusterSimd(bool enable) {
    gClusterSimd = enable && clusterSimdSupported();
    return gClusterSimd;
}

namespace detail {

namespace {
// A queue's fields, for sizing and measuring them together.
template <class Q>
auto lightFields(Q& q) {
    return std::pair{std::array{&q.cx, &q.cy, &q.d, &q.rSq, &q.loX, &q.hiX, &q.loY, &q.hiY, &q.zTermA, &q.zTermB, &q.planeOffset, &q.marginTerm, &q.yTermA,
                                &q.yTermB, &q.invDx, &q.dmin, &q.dmax, &q.apexX, &q.apexY, &q.apexZ, &q.axisX, &q.axisY, &q.axisZ, &q.cosHalf,
                                &q.sinHalf, &q.coneRange},
                     std::array{&q.facesRight, &q.facesLeft, &q.finishes, &q.c0, &q.c1, &q.s0, &q.s1, &q.number, &q.kind}};
}
template <class Q>
auto sliceFields(Q& q) {
    return std::pair{std::array{&q.za, &q.z1, &q.iza, &q.iz1, &q.sd, &q.r2, &q.sr, &q.boxKLo, &q.boxKHi, &q.zPart, &q.margin},
                     std::array{&q.ty0, &q.ty1, &q.sliceBase, &q.sliceLight, &q.sliceCascade}};
}
template <class Q>
auto rowFields(Q& q) {
    return std::pair{std::array{&q.rd, &q.rr, &q.yz},
                     std::array{&q.tx0, &q.tx1, &q.tangent, &q.rowBase, &q.rowLight, &q.rowCascade, &q.simple, &q.stepRows, &q.spotRows,
                                &q.rowNumber, &q.rowRunFirst, &q.rowRunCount}};
}
template <class Fields>
size_t fieldBytes(const Fields& fields) {
    size_t b = 0;
    for (const auto* v : fields.first) b += v->capacity() * sizeof(float);
    for (const auto* v : fields.second) b += v->capacity() * sizeof(int32_t);
    return b;
}
// Grown geometrically, so a frame's queues settle after a few batches and stay.
template <class Fields>
void grow(const Fields& fields, size_t n) {
    if (fields.second[0]->size() >= n) return;
    const size_t size = std::max(n, 2 * fields.second[0]->size());
    for (auto* v : fields.first) v->resize(size);
    for (auto* v : fields.second) v->resize(size);
}
}  // namespace

size_t BatchQueues::bytes() const {
    size_t b = fieldBytes(lightFields(*this)) + fieldBytes(sliceFields(*this)) + fieldBytes(rowFields(*this));
    for (const auto* v : {&itemLight, &itemCascade, &itemSlice, &rowItemSlice, &rowItemRow, &runLight, &runFirst, &runCount})
        b += v->capacity() * sizeof(int32_t);
    b += tileBits.capacity() * sizeof(uint64_t);
    return b;
}

// Eight entries past the last light: the eight-lane fetches load from any light in the batch.
void BatchQueues::reserveLights(size_t n) { grow(lightFields(*this), n + 8); }

void BatchQueues::growItems(size_t n) {
    const size_t size = std::max(n, 2 * itemLight.size());
    for (auto* v : {&itemLight, &itemCascade, &itemSlice}) v->resize(size);
}

void BatchQueues::reserveSlices(size_t n) { grow(sliceFields(*this), n); }

void BatchQueues::growRowItems(size_t n) {
    const size_t size = std::max(n, 2 * rowItemSlice.size());
    for (auto* v : {&rowItemSlice, &rowItemRow}) v->resize(size);
}

void BatchQueues::reserveRows(size_t n) {
    grow(rowFields(*this), n);
    tileBits.resize(tx0.size());
}

void BatchQueues::growRuns(size_t n) {
    const size_t size = std::max(n, 2 * runLight.size());
    for (auto* v : {&runLight, &runFirst, &runCount}) v->resize(size);
}

}  // namespace detail

namespace {

float importance(const Light& l) { return std::max({l.intensity.r, l.intensity.g, l.intensity.b}); }

// Pass 2 of runPasses: each run's light goes to its clusters' write cursors (the batched path's version,
// detail::scatterRunsAvx2, takes a run's first detail::kScatterLanes clusters in fixed steps instead).
void scatterRuns(const uint32_t* spans, size_t words, uint32_t* counts, uint32_t* indices) {
    for (size_t at = 0; at < words; at += 3) {
        const uint32_t light = spans[at];
        uint32_t* cursor = counts + spans[at + 1];
        const uint32_t runLength = spans[at + 2];
        for (uint32_t k = 0; k < runLength; ++k) indices[cursor[k]++] = light;
    }
}
}  // namespace

ClusterAssigner::ClusterAssigner(unsigned threads) {
    threads_ = threads != 0 ? threads : std::max(1u, std::thread::hardware_concurrency());
    pool_ = std::make_unique<WorkerPool>(threads_);
}
ClusterAssigner::~ClusterAssigner() = default;
ClusterAssigner::ClusterAssigner(ClusterAssigner&&) noexcept = default;
ClusterAssigner& ClusterAssigner::operator=(ClusterAssigner&&) noexcept = default;

ClusterAssigner::Worker::Worker() : queues(std::make_unique<detail::BatchQueues>()) {}
ClusterAssigner::Worker::~Worker() = default;
ClusterAssigner::Worker::Worker(Worker&&) noexcept = default;
ClusterAssigner::Worker& ClusterAssigner::Worker::operator=(Worker&&) noexcept = default;

// Pass 1 (per worker, over its share of the lights): the runs of clusters each light reaches, appended
// to the worker's scratch, and a per-cluster count. Then one prefix sum over clusters and workers gives each
// worker its write cursor per cluster, so pass 2 scatters without atomics and the order inside a cluster
// is ascending light number whatever the thread count. traverse(worker, begin, end, visit) calls
// visit(light, first cluster, count) for the runs of lights [begin, end), in light order.
template <class Traverse>
void ClusterAssigner::runPasses(unsigned workerCount, std::span<const Light> lights, uint32_t clusterCount, ClusterLists& out, Traverse&& traverse) {
    const size_t n = lights.size();
    const size_t per = (n + workerCount - 1) / std::max(1u, workerCount);
    out.ranges.resize(clusterCount);
    out.globalCount = static_cast<uint32_t>(globals_.size());
    auto prefix = [&]() noexcept {
        uint64_t running = globals_.size();
        for (uint32_t cl = 0; cl < clusterCount; ++cl) {
            const uint64_t begin = running;
            for (unsigned w = 0; w < workerCount; ++w) {
                const uint32_t count = workers_[w].counts[cl];
                workers_[w].counts[cl] = static_cast<uint32_t>(running);
                running += count;
            }
            out.ranges[cl] = ClusterRange{static_cast<uint32_t>(begin), static_cast<uint32_t>(running - begin)};
        }
        splitScatter(workerCount, out, running - globals_.size());
        // One spare slot per worker past the end: pass 2's runs write their dead lanes there (trimmed below).
        out.indices.resize(running + workerCount);
        std::copy(globals_.begin(), globals_.end(), out.indices.begin());
    };
    auto work = [&](unsigned w, auto& sync) {
        Worker& wk = workers_[w];
        const size_t b = std::min(n, w * per), e = std::min(n, b + per);
        // Per-cluster run starts minus run ends (RunFiler). Padded: pass 2 reads and writes back
        // detail::kScatterLanes cursors from any run's first cluster.
        wk.counts.assign(clusterCount + 1u + detail::kScatterLanes, 0u);
        uint32_t* counts = wk.counts.data();
        if (wk.spans.size() < bucketCount_) wk.spans.resize(bucketCount_);
        wk.bucketCursors.assign(bucketCount_, Worker::BucketCursor{});
        for (uint32_t k = 0; k < bucketCount_; ++k) wk.bucketCursors[k] = {wk.spans[k].data(), wk.spans[k].data() + wk.spans[k].size()};
        Worker::BucketCursor* cursors = wk.bucketCursors.data();
        // Runs are appended through cursors of their own: the vectors only grow (geometrically, kept
        // between frames), so the hot path is three stores, not three push_backs.
        RunFiler filer{&wk, bucketOf_.data(), counts, cursors, bucketCount_};
        traverse(wk, b, e, filer);
        wk.lightsInView = filer.inView;
        uint32_t running = 0;
        for (uint32_t cl = 0; cl < clusterCount; ++cl) {
            running += counts[cl];
            counts[cl] = running;
        }
        sync();
        // Pass 2 by clusters, not by lights: this thread writes the lists of its own buckets, with every
        // worker's runs for them, so no two threads write one cluster's list or cursors. Split by lights,
        // both threads wrote into every cluster's list and the lines they shared went back and forth:
        // on two cores 10k lights took longer than on one (1.93 against 1.85 ms).
        const uint32_t trash = static_cast<uint32_t>(out.indices.size() - workerCount + w);
        const uint32_t kEnd = scatterSplit_[w + 1];
        // Where the next thread's clusters begin: an eight-cursor step must not read or write past it.
        const uint32_t limit = w + 1 < workerCount ? bucketFirst_[kEnd] : UINT32_MAX;
        for (uint32_t k = scatterSplit_[w]; k < kEnd; ++k) {
            for (unsigned v = 0; v < workerCount; ++v) {
                Worker& from = workers_[v];
                const uint32_t* spans = from.spans[k].data();
                const size_t words = static_cast<size_t>(from.bucketCursors[k].at - spans);
                uint32_t* cursorsOf = from.counts.data();
#if LW_CLUSTER_AVX2
                if (detail::clusterSimdActive()) {
                    detail::scatterRunsAvx2(spans, words, cursorsOf, out.indices.data(), trash, limit);
                    continue;
                }
#endif
                scatterRuns(spans, words, cursorsOf, out.indices.data());
            }
        }
    };
    if (workerCount <= 1) {
        work(0, prefix);
    } else {
        std::barrier barrier(static_cast<std::ptrdiff_t>(workerCount), prefix);
        auto sync = [&] { barrier.arrive_and_wait(); };
        auto job = [&](unsigned w) { work(w, sync); };
        pool_->run(workerCount, job);
    }
    out.indices.resize(out.indices.size() - workerCount);
}

// Two runs per step: both bucket cursors are read before either is written, and where the two share a bucket
// (most do: a light's rows lie close) the second follows the first in registers. One run per step waited
// on the store of the cursor it had just moved, a store-to-load round trip per run.
void ClusterAssigner::RunFiler::fileRuns(const int32_t* light, const int32_t* first, const int32_t* count, size_t n) {
    // Locals, not members: the runs' uint32_t stores might alias the members.
    const uint32_t* const bucketOfs = bucketOf;
    uint32_t* const clusterCounts = counts;
    Worker::BucketCursor* const bucketCursors = cursors;
    // Lights with runs, in a loop of its own: the filing loop is short of registers as it is.
    uint32_t lights = inView, last = lastLight;
    for (size_t k = 0; k < n; ++k) {
        lights += static_cast<uint32_t>(light[k]) != last;
        last = static_cast<uint32_t>(light[k]);
    }
    inView = lights;
    lastLight = last;
    // Room for every run in every bucket up front (a dozen buckets per batch of a few hundred runs), so the
    // loop has no test, and no call that would make it keep its values on the stack.
    for (uint32_t b = 0; b < bucketCount; ++b)
        if (static_cast<size_t>(bucketCursors[b].end - bucketCursors[b].at) < 3 * n) grow(b, 3 * n);
    size_t k = 0;
    if (bucketCount == 1) {  // kOneBucketClusters: no bucket to look up
        uint32_t* at = bucketCursors[0].at;
        for (; k < n; ++k) {
            const uint32_t f = static_cast<uint32_t>(first[k]), c = static_cast<uint32_t>(count[k]);
            at[0] = static_cast<uint32_t>(light[k]);
            at[1] = f;
            at[2] = c;
            at += 3;
            ++clusterCounts[f];
            --clusterCounts[f + c];
        }
        bucketCursors[0].at = at;
        return;
    }
    for (; k + 2 <= n; k += 2) {
        const uint32_t l0 = static_cast<uint32_t>(light[k]), f0 = static_cast<uint32_t>(first[k]), n0 = static_cast<uint32_t>(count[k]);
        const uint32_t l1 = static_cast<uint32_t>(light[k + 1]), f1 = static_cast<uint32_t>(first[k + 1]), n1 = static_cast<uint32_t>(count[k + 1]);
        const uint32_t b0 = bucketOfs[f0], b1 = bucketOfs[f1];
        Worker::BucketCursor& c0 = bucketCursors[b0];
        Worker::BucketCursor& c1 = bucketCursors[b1];
        uint32_t* const a0 = c0.at;
        uint32_t* const a1 = b1 == b0 ? a0 + 3 : c1.at;
        a0[0] = l0;
        a0[1] = f0;
        a0[2] = n0;
        a1[0] = l1;
        a1[1] = f1;
        a1[2] = n1;
        c0.at = a0 + 3;
        c1.at = a1 + 3;  // the same cursor where b1 == b0: this store is the later
        ++clusterCounts[f0];
        --clusterCounts[f0 + n0];
        ++clusterCounts[f1];
        --clusterCounts[f1 + n1];
    }
    if (k < n) {
        const uint32_t f = static_cast<uint32_t>(first[k]), c = static_cast<uint32_t>(count[k]);
        Worker::BucketCursor& bc = bucketCursors[bucketOfs[f]];
        bc.at[0] = static_cast<uint32_t>(light[k]);
        bc.at[1] = f;
        bc.at[2] = c;
        bc.at += 3;
        ++clusterCounts[f];
        --clusterCounts[f + c];
    }
}

void ClusterAssigner::RunFiler::grow(uint32_t bucket, size_t words) {
    std::vector<uint32_t>& v = wk->spans[bucket];
    const size_t used = static_cast<size_t>(cursors[bucket].at - v.data());
    v.resize(std::max<size_t>({1024, 2 * v.size(), used + words}));
    cursors[bucket] = {v.data() + used, v.data() + v.size()};
}

void ClusterAssigner::setBuckets(const ClusterGrid& grid, unsigned workerCount) {
    // One thread on a small grid: one bucket. Its write lines lie in L1 or close to it, and filing into
    // several buckets costs more than it saves (kOneBucketClusters).
    const uint32_t clusters = workerCount <= 1 && grid.clusterCount() <= kOneBucketClusters
                                  ? grid.clusterCount()
                                  : std::clamp(grid.clusterCount() / (4u * std::max(1u, workerCount)), 1u, kBucketClusters);
    bucketOf_.resize(grid.clusterCount());
    uint32_t bucket = 0, bucketStart = 0;
    for (const Cascade& k : grid.cascades()) {
        const uint32_t tilesX = static_cast<uint32_t>(k.tilesX);
        const uint32_t rows = static_cast<uint32_t>(k.slices) * static_cast<uint32_t>(k.tilesY);
        for (uint32_t r = 0; r < rows; ++r) {
            const uint32_t start = k.firstCluster + r * tilesX;
            if (start - bucketStart >= clusters) {
                ++bucket;
                bucketStart = start;
            }
            std::fill_n(bucketOf_.begin() + start, tilesX, bucket);
        }
    }
    bucketCount_ = bucket + 1;
    bucketFirst_.assign(bucketCount_ + 1, grid.clusterCount());
    for (uint32_t cl = grid.clusterCount(); cl-- > 0;) bucketFirst_[bucketOf_[cl]] = cl;
}

// Pass 2's buckets per thread, about equal in pairs (the lists' lengths are known once the prefix sum ran).
void ClusterAssigner::splitScatter(unsigned workerCount, const ClusterLists& out, uint64_t pairs) {
    scatterSplit_.assign(workerCount + 1, bucketCount_);
    scatterSplit_[0] = 0;
    if (workerCount <= 1) return;
    uint64_t running = 0;
    unsigned w = 1;
    for (uint32_t k = 0; k < bucketCount_ && w < workerCount; ++k) {
        // Bucket k goes to thread w - 1 while the pairs before it stay below w's share.
        while (w < workerCount && running >= pairs * w / workerCount) scatterSplit_[w++] = k;
        for (uint32_t cl = bucketFirst_[k]; cl < bucketFirst_[k + 1]; ++cl) running += out.ranges[cl].count;
    }
}

void ClusterAssigner::assign(const ClusterGrid& grid, const glm::mat4& viewFromWorld, std::span<const Light> lights, ClusterLists& out) {
    stats_ = AssignStats{};
    globals_.clear();
    for (size_t i = 0; i < lights.size(); ++i)
        if (lights[i].type == LightType::Directional) globals_.push_back(static_cast<uint32_t>(i));
    unsigned workerCount = lights.size() >= parallelThreshold_ ? threads_ : 1u;
    // Each thread's share must outweigh waking it and the serial prefix sum (~0.1 ms together): 1024
    // lights take ~0.18 ms on a core of the CI machine.
    workerCount = static_cast<unsigned>(std::clamp<size_t>(std::min<size_t>(workerCount, lights.size() / kMinLightsPerThread), 1, 256));
    if (workers_.size() < workerCount) workers_.resize(workerCount);
    stats_.simd = detail::clusterSimdActive();
    setBuckets(grid, workerCount);
    if (stats_.simd) {
#if LW_CLUSTER_AVX2
        runPasses(workerCount, lights, grid.clusterCount(), out, [&](Worker& wk, size_t b, size_t e, auto&& visit) {
            detail::clusterSpansBatchAvx2(grid, viewFromWorld, lights.subspan(b, e - b), static_cast<uint32_t>(b), *wk.queues, visit);
        });
#endif
    } else {
        runPasses(workerCount, lights, grid.clusterCount(), out, [&](Worker&, size_t b, size_t e, auto&& visit) {
            for (size_t i = b; i < e; ++i) {
                if (lights[i].type == LightType::Directional) continue;
                const uint32_t light = static_cast<uint32_t>(i);
                forEachClusterSpan(grid, toViewLight(lights[i], viewFromWorld), [&](uint32_t first, uint32_t count) { visit(light, first, count); });
            }
        });
    }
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
    auto tileSpans = [&](const Light& l, auto&& visit) {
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
    setBuckets(grid, 1u);
    runPasses(1u, lights, grid.clusterCount(), out, [&](Worker&, size_t b, size_t e, auto&& visit) {
        for (size_t i = b; i < e; ++i) {
            const uint32_t light = static_cast<uint32_t>(i);
            tileSpans(lights[i], [&](uint32_t first, uint32_t count) { visit(light, first, count); });
        }
    });
    stats_.threads = 1;
    finishLists(lights, out, 1);
}

void ClusterAssigner::finishLists(std::span<const Light> lights, ClusterLists& out, unsigned workerCount) {
    stats_.pairs = out.indices.size() - out.globalCount;
    uint32_t inView = out.globalCount;
    for (unsigned w = 0; w < workerCount; ++w) inView += workers_[w].lightsInView;
    stats_.lightsInView = inView;
    if (out.indices.size() > indexCapacity_) dropToCapacity(lights, out);
    size_t bytes = globals_.capacity() * sizeof(uint32_t) + out.ranges.capacity() * sizeof(ClusterRange) + out.indices.capacity() * sizeof(uint32_t);
    bytes += bucketOf_.capacity() * sizeof(uint32_t);
    for (const auto& w : workers_) {
        bytes += w.counts.capacity() * sizeof(uint32_t) + w.bucketCursors.capacity() * sizeof(Worker::BucketCursor) + w.queues->bytes();
        for (const auto& v : w.spans) bytes += v.capacity() * sizeof(uint32_t);
    }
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
