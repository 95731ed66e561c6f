#pragma once
// CPU light assignment into every potential cluster of a ClusterGrid (thesis §4.2, Paper V: "light
// assignment is done up-front ... into all potential clusters"), and the tiled-shading baseline's
// assignment into screen tiles bounded by a depth pre-pass (§5.2, steps 3-4).
//
// Output is two compact lists, built in two passes with no atomics (count, prefix sum, fill):
//   ranges[cluster] = {offset, count} into `indices`;  indices = light numbers, grouped by cluster,
//   ascending within a cluster. indices[0, globalCount) is the global list (directional lights), which
//   every fragment shades before its cluster's list.
// Both go to the GPU unchanged as integer textures (client/gl/clustered_textures.h).
//
// No fixed light cap: lists grow with the frame. Past `indexCapacity` (what the GPU's textures hold)
// each over-full cluster keeps its most important lights (largest peak intensity) and the rest are
// dropped; stats().droppedPairs says how many, and the first time it happens a warning is logged.
#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include <glm/glm.hpp>

#include "shared/cluster.h"
#include "shared/light.h"

namespace lw {

class WorkerPool;

namespace detail {
struct BatchQueues;
}

// Whether the assignment runs its batched AVX2 traversal (shared/cluster_assign_avx2.h): on where the CPU
// supports it, unless LIGHTWIRE_NO_SIMD is set in the environment. setClusterSimd(false) forces the
// scalar traversal (the benchmark compares the two side by side, a test checks they agree);
// setClusterSimd(true) turns it back on where supported. Both return the state now in effect.
bool clusterSimdSupported();
bool clusterSimdEnabled();
bool setClusterSimd(bool enable);

struct ClusterRange {
    uint32_t offset = 0;  // into ClusterLists::indices
    uint32_t count = 0;
};
// One RG32UI texel per cluster.
static_assert(sizeof(ClusterRange) == 8, "ClusterRange is one RG32UI texel");

struct ClusterLists {
    std::vector<ClusterRange> ranges;  // one per cluster (or tile)
    std::vector<uint32_t> indices;     // one R32UI texel each
    uint32_t globalCount = 0;
};

struct AssignStats {
    uint64_t pairs = 0;         // light-cluster pairs found (before any drop)
    uint64_t droppedPairs = 0;  // pairs dropped to fit indexCapacity
    uint32_t lightsInView = 0;  // lights assigned to at least one cluster, plus global lights
    uint32_t threads = 1;
    bool simd = false;          // the batched AVX2 traversal ran
    size_t cpuBytes = 0;        // scratch + output held by the assigner and the lists it filled
};

class ClusterAssigner {
public:
    // threads: 0 = std::thread::hardware_concurrency(). Threads are used only where they pay (many lights).
    explicit ClusterAssigner(unsigned threads = 0);
    ~ClusterAssigner();
    ClusterAssigner(ClusterAssigner&&) noexcept;
    ClusterAssigner& operator=(ClusterAssigner&&) noexcept;

    // Most indices the consumer can hold (e.g. texture width * max rows). Default: unlimited.
    void setIndexCapacity(uint64_t maxIndices) { indexCapacity_ = maxIndices; }
    // Below this many lights, one thread (waking helpers costs more than it saves).
    void setParallelThreshold(size_t lights) { parallelThreshold_ = lights; }

    // Assigns `lights` (world space) to every cluster of `grid` they may reach.
    void assign(const ClusterGrid& grid, const glm::mat4& viewFromWorld, std::span<const Light> lights, ClusterLists& out);

    // Tiled shading's assignment: `grid` from ClusterGrid::buildTiles, tile t's samples lie within view
    // depths [tileDepthMin[t], tileDepthMax[t]] (min > max: the tile holds no surface, gets no lights).
    void assignTiles(const ClusterGrid& grid, const std::vector<float>& tileDepthMin, const std::vector<float>& tileDepthMax,
                     const glm::mat4& viewFromWorld, std::span<const Light> lights, ClusterLists& out);

    const AssignStats& stats() const { return stats_; }

private:
    struct Worker {
        Worker();
        ~Worker();
        Worker(Worker&&) noexcept;
        Worker& operator=(Worker&&) noexcept;
        // Pass 1: (light, first cluster, count) of each run, one list per bucket of clusters, in light order.
        std::vector<std::vector<uint32_t>> spans;
        struct BucketCursor {
            uint32_t* at = nullptr;   // the bucket's next free word
            uint32_t* end = nullptr;  // past its list's last
        };
        std::vector<BucketCursor> bucketCursors;
        uint32_t lightsInView = 0;  // lights with at least one run, counted in pass 1
        std::vector<uint32_t> counts;  // per cluster (+1): run starts minus run ends, then counts, then write cursors
        std::unique_ptr<detail::BatchQueues> queues;  // the batched traversal's scratch
    };
    // Pass 1's sink for runs: files each run in its bucket's list and counts it, one run at a time (the
    // scalar traversals) or a batch's runs at once (the batched one: a loop of its own, its state in
    // registers, where called run by run from the traversal's loop it went through memory on every run).
    struct RunFiler {
        Worker* wk = nullptr;
        const uint32_t* bucketOf = nullptr;
        uint32_t* counts = nullptr;
        Worker::BucketCursor* cursors = nullptr;
        uint32_t bucketCount = 0;
        uint32_t inView = 0, lastLight = UINT32_MAX;
        void operator()(uint32_t light, uint32_t first, uint32_t count) {
            const uint32_t bucket = bucketOf[first];
            Worker::BucketCursor& bc = cursors[bucket];
            if (bc.end - bc.at < 3) [[unlikely]]
                grow(bucket, 3);
            uint32_t* at = bc.at;
            at[0] = light;
            at[1] = first;
            at[2] = count;
            bc.at = at + 3;
            // Counted as a difference array (+1 where a run starts, -1 past its end): O(1) per run instead of
            // per pair, then one running sum over the clusters. Unsigned wrap-around cancels exactly.
            ++counts[first];
            --counts[first + count];
            inView += light != lastLight;  // runs come in light order
            lastLight = light;
        }
        void fileRuns(const int32_t* light, const int32_t* first, const int32_t* count, size_t n);
        [[gnu::noinline]] void grow(uint32_t bucket, size_t words);  // room for `words` more
    };
    void finishLists(std::span<const Light> lights, ClusterLists& out, unsigned workers);
    template <class Traverse>
    void runPasses(unsigned workerCount, std::span<const Light> lights, uint32_t clusterCount, ClusterLists& out, Traverse&& traverse);
    void dropToCapacity(std::span<const Light> lights, ClusterLists& out);

    unsigned threads_ = 1;
    std::unique_ptr<WorkerPool> pool_;  // threads_ - 1 helpers, kept between frames
    size_t parallelThreshold_ = 4096;
    static constexpr size_t kMinLightsPerThread = 1024;
    uint64_t indexCapacity_ = UINT64_MAX;
    bool warnedDrop_ = false;
    std::vector<Worker> workers_;
    // Pass 2 writes each cluster's lights through its cursor, and with light order first the cursors of every
    // cluster are live at once: thousands of clusters on fine grids, one index cache line each, more than
    // the L1 cache holds. So pass 1 files its runs by bucket of about kBucketClusters consecutive
    // clusters, and pass 2 takes one bucket at a time, its lines staying in L1. A bucket holds whole tile rows (no run crosses
    // one), so each cluster's lights stay in light order. With threads, pass 2 splits the buckets among
    // them: at least four buckets per thread (down to one tile row each) keep the split even.
    static constexpr uint32_t kBucketClusters = 256;
    // Up to this many clusters one thread files every run in one bucket, with no bucket to look up per run:
    // at 1080p that took 6-7 % less time than four buckets on the default grid (894 clusters) for 1k and
    // 10k lights (100k: no change beyond the noise) and 8-9 % less on the 4- and 5-row grids (336, 570).
    // One bucket made no difference on the 8-row grid (2,136) and took 10 % more on the previous grid
    // (3,240), whose write lines are four times L1 (cluster_assign_bench, interleaved rounds).
    static constexpr uint32_t kOneBucketClusters = 1024;
    void setBuckets(const ClusterGrid& grid, unsigned workerCount);
    std::vector<uint32_t> bucketOf_;  // per cluster
    std::vector<uint32_t> bucketFirst_;  // per bucket, its first cluster (+1: the cluster count)
    uint32_t bucketCount_ = 1;
    // Pass 2: thread w writes the lists of buckets [scatterSplit_[w], scatterSplit_[w + 1]).
    void splitScatter(unsigned workerCount, const ClusterLists& out, uint64_t pairs);
    std::vector<uint32_t> scatterSplit_;
    std::vector<uint32_t> globals_;
    AssignStats stats_;
};

// Visits every cluster a view-space light may reach (sphere stepping through slices and tile rows, each
// step shrinking the sphere to its part inside the slab/wedge; a row's columns in closed form from the
// row sphere's tangent planes through the eye and, for a VPL, its surface plane; then the spot's cone
// test), as runs of consecutive cluster numbers: visitSpan(firstCluster, count). A row's clusters are
// consecutive, and all but the spot's cone test keep a row's run in one piece.
template <class Fn>
void forEachClusterSpan(const ClusterGrid& grid, const ViewLight& light, Fn&& visitSpan);
// The same, one cluster at a time (tests and the lighting-computation harness).
template <class Fn>
void forEachCluster(const ClusterGrid& grid, const ViewLight& light, Fn&& visit);

}  // namespace lw

#include "shared/cluster_assign_impl.h"
