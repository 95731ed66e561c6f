#version 450 core
// Page-table extraction of active clusters (Paper IV §4.1, thesis §5.1: "a scheme inspired by page
// tables from virtual memory"): the Keys pass flags the page (uPageClusters consecutive cluster ids) of
// every sample besides its cluster; the flagged pages are compacted; then one workgroup per flagged
// page counts its clusters with non-zero bits (uWrite 0), a scan over the pages places them, and the
// same workgroup writes their ids in increasing order (uWrite 1). The result equals the dense
// compaction, and the work past the page compaction is O(flagged pages x page size), not O(grid).
layout(local_size_x = 64) in;

layout(std430, binding = 0) readonly buffer FrameInfo { uint info[]; };
layout(std430, binding = 1) readonly buffer Bits { uint bits[]; };
layout(std430, binding = 2) readonly buffer ActivePages { uint activePages[]; };
layout(std430, binding = 3) buffer PageCounts { uint pageCounts[]; };  // per flagged page
layout(std430, binding = 4) writeonly buffer Active { uint activeIds[]; };
layout(std430, binding = 5) readonly buffer PageOffsets { uint pageOffsets[]; };

uniform uint uPageClusters;
uniform uint uClusters;
uniform bool uWrite;

shared uint sCount[64];

void main() {
    uint j = gl_WorkGroupID.y * gl_NumWorkGroups.x + gl_WorkGroupID.x;
    if (j >= info[14]) return;  // uniform over the workgroup
    uint t = gl_LocalInvocationID.x;
    uint page = activePages[j];
    // Thread t takes a contiguous run of the page, so the prefix over threads keeps id order.
    uint per = (uPageClusters + 63u) / 64u;
    uint first = min(page * uPageClusters + t * per, uClusters);
    uint last = min(min(first + per, (page + 1u) * uPageClusters), uClusters);
    if (t * per >= uPageClusters) last = first;
    uint mine = 0u;
    for (uint c = first; c < last; ++c) mine += bits[c] != 0u ? 1u : 0u;
    sCount[t] = mine;
    barrier();
    if (!uWrite) {
        if (t == 0u) {
            uint total = 0u;
            for (uint k = 0u; k < 64u; ++k) total += sCount[k];
            pageCounts[j] = total;
        }
        return;
    }
    uint at = pageOffsets[j];
    for (uint k = 0u; k < t; ++k) at += sCount[k];
    for (uint c = first; c < last; ++c)
        if (bits[c] != 0u) activeIds[at++] = c;
}
