#version 450 core
// Light BVH rebuilt every frame (Paper IV §4.1): view-space bounding spheres, their bounds by reduction,
// 30-bit Morton codes of the sphere centres (sorted by gpu_primitives' radix sort between the MORTON and
// GATHER kernels), then 32-wide nodes level by level, each box the reduction of its 32 children.
// KERNEL selects the entry point: 0 PREP, 1 MORTON, 2 GATHER, 3 NODES.
#ifndef KERNEL
#define KERNEL 0
#endif
layout(local_size_x = 256) in;

struct PackedLight { vec4 t0; vec4 t1; vec4 t2; vec4 t3; };  // client/gl/light_texture.h's PackedLight
struct Box { vec4 lo; vec4 hi; };
layout(std430, binding = 0) readonly buffer Lights { PackedLight lights[]; };
layout(std430, binding = 1) readonly buffer LocalIndex { uint localIndex[]; };
layout(std430, binding = 2) buffer Spheres { vec4 spheres[]; };
layout(std430, binding = 3) buffer SceneBox { uint sceneBox[6]; };  // order-preserving uints: min xyz, max xyz
layout(std430, binding = 4) buffer Keys { uint keys[]; };
layout(std430, binding = 5) buffer Values { uint values[]; };
layout(std430, binding = 6) buffer Sorted { vec4 sorted[]; };
layout(std430, binding = 7) buffer Nodes { Box nodes[]; };

uniform uint uCount;
uniform mat4 uViewFromWorld;
uniform uint uChildOffset;   // NODES: first child node (unused when uChildSpheres)
uniform uint uChildCount;
uniform uint uParentOffset;
uniform bool uChildSpheres;  // NODES: level 0, children are sorted spheres

uint orderedBits(float f) {
    uint u = floatBitsToUint(f);
    return (u & 0x80000000u) != 0u ? ~u : u | 0x80000000u;
}
float fromOrdered(uint u) { return uintBitsToFloat((u & 0x80000000u) != 0u ? u & 0x7fffffffu : ~u); }

// Spreads the low 10 bits of v to every third bit.
uint spread3(uint v) {
    v = (v | (v << 16)) & 0x030000ffu;
    v = (v | (v << 8)) & 0x0300f00fu;
    v = (v | (v << 4)) & 0x030c30c3u;
    v = (v | (v << 2)) & 0x09249249u;
    return v;
}

shared vec3 sLo[256];
shared vec3 sHi[256];

void main() {
    uint i = gl_GlobalInvocationID.x;
#if KERNEL == 0
    vec3 c = vec3(0.0);
    bool valid = i < uCount;
    if (valid) {
        PackedLight l = lights[localIndex[i]];
        c = (uViewFromWorld * vec4(l.t0.xyz, 1.0)).xyz;
        spheres[i] = vec4(c, l.t0.w);
    }
    uint t = gl_LocalInvocationID.x;
    sLo[t] = valid ? c : vec3(3.0e38);
    sHi[t] = valid ? c : vec3(-3.0e38);
    barrier();
    for (uint s = gl_WorkGroupSize.x / 2u; s > 0u; s >>= 1) {
        if (t < s) {
            sLo[t] = min(sLo[t], sLo[t + s]);
            sHi[t] = max(sHi[t], sHi[t + s]);
        }
        barrier();
    }
    if (t == 0u) {
        atomicMin(sceneBox[0], orderedBits(sLo[0].x));
        atomicMin(sceneBox[1], orderedBits(sLo[0].y));
        atomicMin(sceneBox[2], orderedBits(sLo[0].z));
        atomicMax(sceneBox[3], orderedBits(sHi[0].x));
        atomicMax(sceneBox[4], orderedBits(sHi[0].y));
        atomicMax(sceneBox[5], orderedBits(sHi[0].z));
    }
#elif KERNEL == 1
    if (i >= uCount) return;
    vec3 lo = vec3(fromOrdered(sceneBox[0]), fromOrdered(sceneBox[1]), fromOrdered(sceneBox[2]));
    vec3 hi = vec3(fromOrdered(sceneBox[3]), fromOrdered(sceneBox[4]), fromOrdered(sceneBox[5]));
    vec3 q = clamp((spheres[i].xyz - lo) / max(hi - lo, vec3(1e-30)), 0.0, 1.0) * 1023.0;
    uvec3 u = uvec3(q);
    keys[i] = spread3(u.x) | (spread3(u.y) << 1) | (spread3(u.z) << 2);
    values[i] = i;
#elif KERNEL == 2
    if (i >= uCount) return;
    sorted[i] = spheres[values[i]];
#else
    if (i >= uCount) return;
    uint first = i * 32u;
    uint last = min(first + 32u, uChildCount);
    vec3 lo = vec3(3.0e38), hi = vec3(-3.0e38);
    for (uint k = first; k < last; ++k) {
        if (uChildSpheres) {
            vec4 s = sorted[k];
            lo = min(lo, s.xyz - s.w);
            hi = max(hi, s.xyz + s.w);
        } else {
            Box b = nodes[uChildOffset + k];
            lo = min(lo, b.lo.xyz);
            hi = max(hi, b.hi.xyz);
        }
    }
    nodes[uParentOffset + i] = Box(vec4(lo, 0.0), vec4(hi, 0.0));
#endif
}
