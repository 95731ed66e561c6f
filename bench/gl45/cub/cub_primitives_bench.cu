// CUB twin of gl45_primitives_bench, for side-by-side figures measured in the same run on the GPU machine
// (not built by CMake: no CUDA on the development machines). Same rows, same inputs, median of --runs
// CUDA-event timings after one warm-up:
//   nvcc -O3 -std=c++17 -arch=sm_90 -o cub_primitives_bench bench/gl45/cub/cub_primitives_bench.cu && ./cub_primitives_bench 20 28 9
#include <cub/cub.cuh>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <vector>

#define CHECK(x)                                                                                  \
    do {                                                                                          \
        cudaError_t e_ = (x);                                                                     \
        if (e_ != cudaSuccess) {                                                                  \
            std::fprintf(stderr, "%s:%d: %s: %s\n", __FILE__, __LINE__, #x, cudaGetErrorString(e_)); \
            std::exit(1);                                                                         \
        }                                                                                         \
    } while (0)

struct NonZero {
    __host__ __device__ bool operator()(unsigned x) const { return x != 0u; }
};

template <class Prepare, class Body>
double timeIt(int runs, Prepare prepare, Body body) {
    cudaEvent_t a, b;
    CHECK(cudaEventCreate(&a));
    CHECK(cudaEventCreate(&b));
    std::vector<double> ms;
    for (int r = -1; r < runs; ++r) {
        prepare();
        CHECK(cudaDeviceSynchronize());
        CHECK(cudaEventRecord(a));
        body();
        CHECK(cudaEventRecord(b));
        CHECK(cudaEventSynchronize(b));
        float t = 0;
        CHECK(cudaEventElapsedTime(&t, a, b));
        if (r >= 0) ms.push_back(t);
    }
    std::sort(ms.begin(), ms.end());
    return ms[ms.size() / 2];
}

void row(const char* op, size_t n, int k, double ms, double bytes, size_t temp) {
    std::printf("%-14s 2^%-3d %11zu %10.4f %9.2f %9.1f %14zu\n", op, k, n, ms, double(n) / (ms * 1e6),
                bytes / (ms * 1e6), temp);
    std::fflush(stdout);
}

int main(int argc, char** argv) {
    const int minLog2 = argc > 1 ? std::atoi(argv[1]) : 20;
    const int maxLog2 = argc > 2 ? std::atoi(argv[2]) : 28;
    const int runs = argc > 3 ? std::atoi(argv[3]) : 9;
    cudaDeviceProp prop;
    CHECK(cudaGetDeviceProperties(&prop, 0));
    std::printf("CUB %d.%d.%d on %s (%d SMs)\n", CUB_MAJOR_VERSION, CUB_MINOR_VERSION, CUB_SUBMINOR_VERSION, prop.name,
                prop.multiProcessorCount);
    std::printf("%-14s %-5s %11s %10s %9s %9s %14s\n", "op", "N", "elements", "ms", "Gelem/s", "GB/s", "temp bytes");
    const size_t maxN = size_t(1) << maxLog2;
    unsigned *a, *b, *pristine, *count;
    CHECK(cudaMalloc(&a, maxN * 4));
    CHECK(cudaMalloc(&b, maxN * 4));
    CHECK(cudaMalloc(&pristine, maxN * 4));
    CHECK(cudaMalloc(&count, 4));
    std::mt19937 rng(1234);
    std::vector<unsigned> host(maxN);
    for (int k = minLog2; k <= maxLog2; ++k) {
        const size_t n = size_t(1) << k;
        const int ni = int(n);
        row("copy", n, k,
            timeIt(runs, [] {}, [&] { CHECK(cudaMemcpyAsync(b, a, n * 4, cudaMemcpyDeviceToDevice)); }), 8.0 * n, 0);

        for (size_t i = 0; i < n; ++i) host[i] = (rng() & 1u) != 0 ? (rng() | 1u) : 0u;
        const size_t kept = size_t(std::count_if(host.begin(), host.begin() + n, [](unsigned x) { return x != 0; }));
        CHECK(cudaMemcpy(a, host.data(), n * 4, cudaMemcpyHostToDevice));
        size_t tempBytes = 0;
        CHECK(cub::DeviceSelect::If(nullptr, tempBytes, a, b, count, ni, NonZero()));
        void* temp;
        CHECK(cudaMalloc(&temp, tempBytes));
        row("compact 50%", n, k,
            timeIt(runs, [] {}, [&] { CHECK(cub::DeviceSelect::If(temp, tempBytes, a, b, count, ni, NonZero())); }),
            4.0 * double(n + kept), tempBytes);
        CHECK(cudaFree(temp));

        for (size_t i = 0; i < n; ++i) host[i] = rng() & 0xffu;
        CHECK(cudaMemcpy(a, host.data(), n * 4, cudaMemcpyHostToDevice));
        CHECK(cub::DeviceScan::ExclusiveSum(nullptr, tempBytes, a, b, ni));
        CHECK(cudaMalloc(&temp, tempBytes));
        row("exclusive scan", n, k,
            timeIt(runs, [] {}, [&] { CHECK(cub::DeviceScan::ExclusiveSum(temp, tempBytes, a, b, ni)); }), 8.0 * n,
            tempBytes);
        CHECK(cudaFree(temp));

        for (size_t i = 0; i < n; ++i) host[i] = rng();
        CHECK(cudaMemcpy(pristine, host.data(), n * 4, cudaMemcpyHostToDevice));
        // DoubleBuffer: CUB ping-pongs between a and b, like the GL version's internal buffer.
        cub::DoubleBuffer<unsigned> keys(a, b);
        CHECK(cub::DeviceRadixSort::SortKeys(nullptr, tempBytes, keys, ni));
        CHECK(cudaMalloc(&temp, tempBytes));
        row("sort keys u32", n, k,
            timeIt(
                runs, [&] { CHECK(cudaMemcpy(a, pristine, n * 4, cudaMemcpyDeviceToDevice)); keys = cub::DoubleBuffer<unsigned>(a, b); },
                [&] { CHECK(cub::DeviceRadixSort::SortKeys(temp, tempBytes, keys, ni)); }),
            32.0 * n, tempBytes + n * 4);
        CHECK(cudaFree(temp));
    }
    return 0;
}
