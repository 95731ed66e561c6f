#version 450 core
// The GPU side of the frame's sizes, so no count is read back inside a frame (Paper IV §4.1 keeps the
// pipeline on the GPU): one thread turns the compaction's count into the glDispatchComputeIndirect
// records of Bounds and Assign (ARGS), the scanned list counts into the list need (TOTAL), and the page
// compaction's count into the page pass's record (PAGES). Word layout: clustered_deferred.cpp's kInfo*.
#ifndef KERNEL
#define KERNEL 0
#endif
layout(local_size_x = 1) in;

layout(std430, binding = 0) buffer FrameInfo { uint info[]; };
layout(std430, binding = 1) readonly buffer Counts { uint counts[]; };
layout(std430, binding = 2) readonly buffer Offsets { uint offsets[]; };

uniform bool uGroupTraversal;
uniform uint uScanCount;  // TOTAL: elements the scan ran over (counts past the active ones are 0)
uniform uint uPages;      // ARGS: pages of the page table's scan (0: dense compaction gave the count)

// (x, y, 1) workgroups for n one-workgroup items: GL guarantees 65535 per dimension, so fold into y.
void writeFolded(uint at, uint n) {
    uint x = min(n, 65535u);
    info[at] = x;
    info[at + 1u] = x == 0u ? 1u : (n + x - 1u) / x;
    info[at + 2u] = 1u;
}

void main() {
#if KERNEL == 0
    if (uPages > 0u) info[0] = offsets[uPages - 1u] + counts[uPages - 1u];
    uint n = info[0];
    info[1] = 0u;
    info[2] = 0u;
    info[3] = 0u;
    info[4] = 0u;
    info[5] = (n + 63u) / 64u;
    info[6] = 1u;
    info[7] = 1u;
    if (uGroupTraversal) {
        writeFolded(8u, n);
    } else {
        info[8] = (n + 63u) / 64u;
        info[9] = 1u;
        info[10] = 1u;
    }
#elif KERNEL == 1
    info[1] = uScanCount == 0u ? 0u : offsets[uScanCount - 1u] + counts[uScanCount - 1u];
#else
    writeFolded(11u, info[14]);
#endif
}
