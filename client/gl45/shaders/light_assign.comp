#version 450 core
// Assign pass (Paper IV §4.1): each active cluster walks the 32-wide light BVH from the root, keeping
// one 32-bit mask of children still to visit per level (a stack of at most 8 words), and collects the
// lights whose sphere overlaps its explicit box. Run twice: counting (uFill false), then, after an
// exclusive scan of the counts, writing the compact per-cluster lists at the scanned offsets.
// GROUP 1 is Paper IV's layout: one 32-wide workgroup per cluster, lane k tests child k of the node
// (the 32 child boxes are one contiguous, coalesced read), and every lane ORs the 32 hit bits from
// shared memory (broadcast reads; a version merging them with a shared atomicOr returned empty masks
// on llvmpipe 22.3). A leaf node's lights are written by all lanes at once. GROUP 0: one thread per
// cluster tests the children one after another. Both write each list in the same (Morton) order.
#ifndef GROUP
#define GROUP 1
#endif
#if GROUP
layout(local_size_x = 32) in;
#else
layout(local_size_x = 64) in;
#endif

struct Box { vec4 lo; vec4 hi; };
layout(std430, binding = 0) readonly buffer Bounds { Box bounds[]; };
layout(std430, binding = 1) readonly buffer Nodes { Box nodes[]; };
layout(std430, binding = 2) readonly buffer Sorted { vec4 sorted[]; };
layout(std430, binding = 3) readonly buffer Values { uint values[]; };
layout(std430, binding = 4) readonly buffer LocalIndex { uint localIndex[]; };
layout(std430, binding = 5) buffer Counts { uint counts[]; };
layout(std430, binding = 6) readonly buffer Offsets { uint offsets[]; };
layout(std430, binding = 7) writeonly buffer Lists { uint lists[]; };

uniform uint uActiveCount;
uniform uint uLightCount;  // local lights (leaves)
uniform int uLevels;       // node levels; level uLevels - 1 is the single root
uniform uint uLevelOffset[8];
uniform uint uLevelCount[8];
uniform bool uFill;

bool boxOverlaps(Box a, Box b) { return all(lessThanEqual(a.lo.xyz, b.hi.xyz)) && all(lessThanEqual(b.lo.xyz, a.hi.xyz)); }

// The exact sphere-box test of shared/cluster.h's sphereOverlapsBox.
bool sphereOverlaps(vec4 s, Box b) {
    vec3 d = s.xyz - clamp(s.xyz, b.lo.xyz, b.hi.xyz);
    return dot(d, d) <= s.w * s.w;
}

// Children of `node` at `level` that overlap the cluster, as bits.
uint childMask(int level, uint node, Box cluster) {
    uint first = node * 32u;
    uint last = min(first + 32u, level == 0 ? uLightCount : uLevelCount[level - 1]);
    uint mask = 0u;
    for (uint k = first; k < last; ++k) {
        bool hit = level == 0 ? sphereOverlaps(sorted[k], cluster) : boxOverlaps(nodes[uLevelOffset[level - 1] + k], cluster);
        if (hit) mask |= 1u << (k - first);
    }
    return mask;
}

#if GROUP
shared uint sHit[32];

// The children of `node` at `level` that overlap the cluster, as bits: lane k tests child k.
uint groupChildMask(int level, uint node, Box cluster) {
    uint lane = gl_LocalInvocationID.x;
    uint k = node * 32u + lane;
    bool hit = false;
    if (k < (level == 0 ? uLightCount : uLevelCount[level - 1]))
        hit = level == 0 ? sphereOverlaps(sorted[k], cluster) : boxOverlaps(nodes[uLevelOffset[level - 1] + k], cluster);
    sHit[lane] = hit ? 1u << lane : 0u;
    memoryBarrierShared();
    barrier();
    uint mask = 0u;
    for (uint j = 0u; j < 32u; ++j) mask |= sHit[j];
    barrier();  // every lane has read sHit before the next call writes it
    return mask;
}

void main() {
    // Everything below is uniform across the workgroup (one cluster), as barrier() requires.
    uint i = gl_WorkGroupID.y * gl_NumWorkGroups.x + gl_WorkGroupID.x;
    if (i >= uActiveCount) return;
    uint lane = gl_LocalInvocationID.x;
    uint count = 0u;
    if (uLightCount > 0u) {
        Box cluster = bounds[i];
        uint base = uFill ? offsets[i] : 0u;
        uint stack[8];
        int top = uLevels - 1;
        int level = top;
        uint node = 0u;
        uint mask = boxOverlaps(nodes[uLevelOffset[top]], cluster) ? groupChildMask(top, 0u, cluster) : 0u;
        while (true) {
            if (level == 0) {
                // A leaf node: its overlapping lights, written in order by the lanes whose bit is set.
                uint below = mask & ((1u << lane) - 1u);
                if (uFill && (mask & (1u << lane)) != 0u) lists[base + count + uint(bitCount(below))] = localIndex[values[node * 32u + lane]];
                count += uint(bitCount(mask));
                mask = 0u;
            }
            if (mask == 0u) {
                if (level == top) break;
                ++level;
                node >>= 5;
                mask = stack[level];
                continue;
            }
            uint child = node * 32u + uint(findLSB(mask));
            mask &= mask - 1u;
            stack[level] = mask;
            --level;
            node = child;
            mask = groupChildMask(level, child, cluster);
        }
    }
    if (!uFill && lane == 0u) counts[i] = count;
}
#else
void main() {
    uint i = gl_GlobalInvocationID.x;
    if (i >= uActiveCount) return;
    uint count = 0u;
    if (uLightCount > 0u) {
        Box cluster = bounds[i];
        uint base = uFill ? offsets[i] : 0u;
        uint stack[8];
        int top = uLevels - 1;
        int level = top;
        uint node = 0u;
        uint mask = boxOverlaps(nodes[uLevelOffset[top]], cluster) ? childMask(top, 0u, cluster) : 0u;
        while (true) {
            if (mask == 0u) {
                if (level == top) break;
                ++level;
                node >>= 5;
                mask = stack[level];
                continue;
            }
            uint child = node * 32u + uint(findLSB(mask));
            mask &= mask - 1u;
            if (level == 0) {
                if (uFill) lists[base + count] = localIndex[values[child]];
                ++count;
            } else {
                stack[level] = mask;
                --level;
                node = child;
                mask = childMask(level, child, cluster);
            }
        }
    }
    if (!uFill) counts[i] = count;
}
#endif
