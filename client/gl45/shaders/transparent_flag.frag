#version 450 core
// Transparency flagging (thesis §5.1: clusters may be flagged from any fragment with image stores or
// atomics, not only from the depth buffer): transparent geometry is drawn after the G-buffer with depth
// test LESS against the opaque depth and no depth or colour writes, and each fragment merges its §5.1
// occupancy bits into its cluster's word exactly as cluster_keys.comp does for an opaque sample, so the
// compaction finds its cluster active and the assignment gives it a light list. uSupport (5D, after
// the Bounds pass) instead adds the fragment to its cluster's cone support, as cone_support.comp.
layout(early_fragment_tests) in;

layout(std430, binding = 0) buffer Bits { uint bits[]; };
layout(std430, binding = 1) buffer ZRange { uint zRange[]; };
layout(std430, binding = 3) writeonly buffer PageFlags { uint pageFlags[]; };
layout(std430, binding = 4) buffer NormalBits { uint normalBits[]; };
layout(std430, binding = 5) readonly buffer ActiveIndex { uint activeIndex[]; };
layout(std430, binding = 6) readonly buffer Cones { vec4 cones[]; };
layout(std430, binding = 7) buffer BoundsWords { uint boxWords[]; };  // as cone_support.comp

uniform mat4 uViewFromWorld;
uniform vec3 uCameraPosition;
uniform ivec2 uSize;
uniform int uTilePx;
uniform ivec3 uGrid;
uniform float uNear;
uniform float uInvLogSliceRatio;
uniform bool uTiled;
uniform int uNormalGrid;
uniform mat3 uViewRotation;
uniform bool uPageTable;
uniform uint uPageClusters;
uniform bool uSupport;

uint orderedBits(float f) {
    uint u = floatBitsToUint(f);
    return (u & 0x80000000u) != 0u ? ~u : u | 0x80000000u;
}

in vec3 vWorldPosition;
in vec3 vNormal;
in vec3 vAlbedo;

// As cluster_keys.comp.
uint normalCellOf(vec3 n, int grid, out uint sub) {
    vec3 a = abs(n);
    int axis = a.x >= a.y && a.x >= a.z ? 0 : (a.y >= a.z ? 1 : 2);
    float major = max(a[axis], 1e-30);
    int face = 2 * axis + (n[axis] < 0.0 ? 1 : 0);
    vec2 f = (vec2(n[(axis + 1) % 3], n[(axis + 2) % 3]) / major + 1.0) * 0.5 * float(grid);
    ivec2 i = clamp(ivec2(f), ivec2(0), ivec2(grid - 1));
    ivec2 s = clamp(ivec2((f - vec2(i)) * 16.0), ivec2(0), ivec2(15));
    sub = (1u << uint(s.x)) | (1u << uint(16 + s.y));
    return uint((face * grid + i.y) * grid + i.x);
}

void main() {
    ivec2 p = ivec2(gl_FragCoord.xy);
    // precise: the flag and the shade programs must compute the same key bit for bit (no contraction).
    precise float depth = max(-(uViewFromWorld * vec4(vWorldPosition, 1.0)).z, 1e-30);
    ivec2 tile = p / uTilePx;
    int slice = 0;
    float fz = 0.0;
    if (!uTiled) {
        float s = log(max(depth, uNear) / uNear) * uInvLogSliceRatio;
        slice = clamp(int(s), 0, uGrid.z - 1);
        fz = clamp(s - float(slice), 0.0, 0.999999);
    }
    uint cluster = uint((slice * uGrid.y + tile.y) * uGrid.x + tile.x);
    if (uNormalGrid > 0) {
        precise vec3 n = normalize(vNormal);
        if (dot(n, uCameraPosition - vWorldPosition) < 0.0) n = -n;
        precise vec3 viewNormal = uViewRotation * n;
        uint sub;
        cluster = cluster * uint(6 * uNormalGrid * uNormalGrid) + normalCellOf(viewNormal, uNormalGrid, sub);
        if (!uSupport) atomicOr(normalBits[cluster], sub);
    }
    if (uSupport) {
        uint a = activeIndex[cluster];
        vec3 v = (uViewFromWorld * vec4(vWorldPosition, 1.0)).xyz;
        atomicMin(boxWords[8u * a + 3u], orderedBits(dot(cones[a].xyz, v)));
        return;
    }
    if (uPageTable) pageFlags[cluster / uPageClusters] = 1u;
    ivec2 cell = clamp(((p - tile * uTilePx) * 10 + 5) / uTilePx, ivec2(0), ivec2(9));
    int cz = min(int(fz * 10.0), 9);
    atomicOr(bits[cluster], (1u << uint(cell.x)) | (1u << uint(10 + cell.y)) | (1u << uint(20 + cz)));
    if (uTiled) {
        atomicMin(zRange[2u * cluster], floatBitsToUint(depth));
        atomicMax(zRange[2u * cluster + 1u], floatBitsToUint(depth));
    }
}
