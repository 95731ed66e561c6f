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
// The fill writes no entry past uListCapacity: a cluster whose list does not fit keeps the part that does
// (counts[] is rewritten to it) and raises the frame's overflow flag, which sizes the next frame.
// The count pass adds its sphere/box tests to the frame's 64-bit tally (one atomic per cluster).
// 5D (uCones): a light, or a node whose box's sphere holds its lights, is also culled when it lies
// wholly behind every surface the cluster's normal cone allows (Olsson et al. 2012).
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
layout(std430, binding = 8) buffer FrameInfo { uint info[]; };  // [0] active, [2] overflow, [3..4] tests
layout(std430, binding = 9) readonly buffer Cones { vec4 cones[]; };  // per active cluster: axis, half-angle
uniform uint uLightCount;  // local lights (leaves)
uniform int uLevels;       // node levels; level uLevels - 1 is the single root
uniform uint uLevelOffset[8];
uniform uint uLevelCount[8];
uniform bool uFill;
uniform uint uListCapacity;  // entries the list buffer holds
uniform bool uCones;

// Cluster geometry for the 5D test: the sphere around its box, its normal cone and the cone support.
struct Cull { vec4 sphere; vec4 cone; float support; };

float fromOrdered(uint u) { return uintBitsToFloat((u & 0x80000000u) != 0u ? u & 0x7fffffffu : ~u); }

// True when sphere s lies behind the plane of every (sample, normal) pair the cluster allows: for every
// sample p and normal n of the cone (axis a, half-angle t), dot(n, w) + s.w <= 0 with w = s.xyz - p.
// The largest dot(n, w) over the cone is |w| cos(angle(a, w) - t) = dot(a, w) cos t + |w x a| sin t
// (and when w lies inside the cone, where it is |w|, that bound is positive too, so nothing is culled);
// over the samples dot(a, w) <= dot(a, s.xyz) - support (cone_support.comp) and |w x a| is bounded by
// the box's sphere, so the test is conservative, and for a flat surface's narrow explicit cone nearly
// the exact plane test. shared/light.h gives such a light no irradiance at any of the cluster's
// samples, so culling it changes no image.
bool coneCulls(vec4 s, Cull k) {
    if (!uCones || k.cone.w >= 1.5707963) return false;
    vec3 a = k.cone.xyz;
    float along = dot(a, s.xyz) - k.support;
    vec3 d = s.xyz - k.sphere.xyz;
    float across = length(d - a * dot(a, d)) + k.sphere.w;
    // Slack for the float error of view-space positions (relative to the distances involved).
    float slack = 1e-5 * (abs(k.support) + length(s.xyz) + s.w + k.sphere.w);
    return along * cos(k.cone.w) + across * sin(k.cone.w) + s.w <= -slack;
}

Cull cullOf(uint i, Box b) {
    Cull k;
    k.sphere = vec4(0.5 * (b.lo.xyz + b.hi.xyz), 0.5 * length(b.hi.xyz - b.lo.xyz));
    k.cone = uCones ? cones[i] : vec4(0.0);
    k.support = uCones ? fromOrdered(floatBitsToUint(b.lo.w)) : 0.0;  // cone_support.comp's word
    return k;
}

vec4 nodeSphere(Box b) { return vec4(0.5 * (b.lo.xyz + b.hi.xyz), 0.5 * length(b.hi.xyz - b.lo.xyz)); }

void addTests(uint tests) {
    uint before = atomicAdd(info[3], tests);
    if (before + tests < before) atomicAdd(info[4], 1u);
}

bool boxOverlaps(Box a, Box b) { return all(lessThanEqual(a.lo.xyz, b.hi.xyz)) && all(lessThanEqual(b.lo.xyz, a.hi.xyz)); }

// The exact sphere-box test of shared/cluster.h's sphereOverlapsBox.
bool sphereOverlaps(vec4 s, Box b) {
    vec3 d = s.xyz - clamp(s.xyz, b.lo.xyz, b.hi.xyz);
    return dot(d, d) <= s.w * s.w;
}

// Children of `node` at `level` that overlap the cluster, as bits.
bool childHit(int level, uint k, Box cluster, Cull cull) {
    if (level == 0) {
        vec4 s = sorted[k];
        return sphereOverlaps(s, cluster) && !coneCulls(s, cull);
    }
    Box b = nodes[uLevelOffset[level - 1] + k];
    return boxOverlaps(b, cluster) && !coneCulls(nodeSphere(b), cull);
}

uint childMask(int level, uint node, Box cluster, Cull cull, inout uint tests) {
    uint first = node * 32u;
    uint last = min(first + 32u, level == 0 ? uLightCount : uLevelCount[level - 1]);
    uint mask = 0u;
    for (uint k = first; k < last; ++k)
        if (childHit(level, k, cluster, cull)) mask |= 1u << (k - first);
    tests += last - first;
    return mask;
}

// Count pass: the list length and the tests. Fill pass: the length that fit, and the overflow flag.
void finish(uint i, uint base, uint count, uint tests, bool leader) {
    if (!leader) return;
    if (!uFill) {
        counts[i] = count;
        addTests(tests);
        return;
    }
    uint fits = uListCapacity - min(base, uListCapacity);
    if (count > fits) {
        counts[i] = fits;
        atomicOr(info[2], 1u);
    }
}

#if GROUP
shared uint sHit[32];

// The children of `node` at `level` that overlap the cluster, as bits: lane k tests child k.
uint groupChildMask(int level, uint node, Box cluster, Cull cull, inout uint tests) {
    uint lane = gl_LocalInvocationID.x;
    uint k = node * 32u + lane;
    uint limit = level == 0 ? uLightCount : uLevelCount[level - 1];
    bool hit = false;
    if (k < limit) hit = childHit(level, k, cluster, cull);
    tests += min(32u, limit - node * 32u);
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
    if (i >= info[0]) return;
    uint lane = gl_LocalInvocationID.x;
    uint count = 0u, tests = 0u;
    uint base = uFill ? offsets[i] : 0u;
    if (uLightCount > 0u) {
        Box cluster = bounds[i];
        Cull cull = cullOf(i, cluster);
        uint stack[8];
        int top = uLevels - 1;
        int level = top;
        uint node = 0u;
        uint mask = boxOverlaps(nodes[uLevelOffset[top]], cluster) ? groupChildMask(top, 0u, cluster, cull, tests) : 0u;
        while (true) {
            if (level == 0) {
                // A leaf node: its overlapping lights, written in order by the lanes whose bit is set.
                uint below = mask & ((1u << lane) - 1u);
                uint at = base + count + uint(bitCount(below));
                if (uFill && (mask & (1u << lane)) != 0u && at < uListCapacity) lists[at] = localIndex[values[node * 32u + lane]];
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
            mask = groupChildMask(level, child, cluster, cull, tests);
        }
    }
    finish(i, base, count, tests, lane == 0u);
}
#else
void main() {
    uint i = gl_GlobalInvocationID.x;
    if (i >= info[0]) return;
    uint count = 0u, tests = 0u;
    uint base = uFill ? offsets[i] : 0u;
    if (uLightCount > 0u) {
        Box cluster = bounds[i];
        Cull cull = cullOf(i, cluster);
        uint stack[8];
        int top = uLevels - 1;
        int level = top;
        uint node = 0u;
        uint mask = boxOverlaps(nodes[uLevelOffset[top]], cluster) ? childMask(top, 0u, cluster, cull, tests) : 0u;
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
                if (uFill && base + count < uListCapacity) lists[base + count] = localIndex[values[child]];
                ++count;
            } else {
                stack[level] = mask;
                --level;
                node = child;
                mask = childMask(level, child, cluster, cull, tests);
            }
        }
    }
    finish(i, base, count, tests, true);
}
#endif
