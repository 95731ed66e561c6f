#version 450 core
// Bounds pass (thesis §5.1): the explicit view-space box of each active cluster from its 10^3
// occupancy bits: the lowest and highest set bit of each 10-bit field (findLSB / findMSB) select the
// sub-range of the tile's pixels and of the slice's depths that holds samples. Also writes the dense
// cluster -> active index map the Shade pass looks lists up with. In 5D each cluster also gets Paper
// IV's explicit normal cone: the key's cube-face cell narrowed to the 16x16 sub-cells its samples'
// normals set (Keys), as GpuClusterGrid::normalCone computes a cell's cone: axis through the centre of
// the face rectangle, half-angle to its farthest corner (a convex spherical quad's farthest point).
layout(local_size_x = 64) in;

layout(std430, binding = 0) readonly buffer Bits { uint bits[]; };
layout(std430, binding = 1) readonly buffer ZRange { uint zRange[]; };
layout(std430, binding = 2) readonly buffer Active { uint activeIds[]; };
layout(std430, binding = 3) writeonly buffer ActiveIndex { uint activeIndex[]; };
struct Box { vec4 lo; vec4 hi; };
layout(std430, binding = 4) writeonly buffer Bounds { Box bounds[]; };
layout(std430, binding = 5) readonly buffer FrameInfo { uint info[]; };  // info[0]: active clusters
layout(std430, binding = 6) readonly buffer NormalBits { uint normalBits[]; };
layout(std430, binding = 7) writeonly buffer Cones { vec4 cones[]; };

uniform int uNormalCells;
uniform int uNormalGrid;

vec3 faceDirection(int axis, float sign, vec2 uv) {
    vec3 d;
    d[axis] = sign;
    d[(axis + 1) % 3] = uv.x;
    d[(axis + 2) % 3] = uv.y;
    return normalize(d);
}

vec4 normalCone(uint cell, uint sub) {
    int n = uNormalGrid;
    int face = int(cell) / (n * n);
    ivec2 i = ivec2(int(cell) % n, (int(cell) / n) % n);
    uvec2 f = uvec2(sub & 0xffffu, sub >> 16);
    vec2 lo = -1.0 + 2.0 * (vec2(i) + vec2(findLSB(f)) / 16.0) / float(n);
    vec2 hi = -1.0 + 2.0 * (vec2(i) + vec2(findMSB(f) + 1) / 16.0) / float(n);
    int axis = face / 2;
    float sign = face % 2 == 0 ? 1.0 : -1.0;
    vec3 a = faceDirection(axis, sign, 0.5 * (lo + hi));
    float c = min(min(dot(a, faceDirection(axis, sign, lo)), dot(a, faceDirection(axis, sign, hi))),
                  min(dot(a, faceDirection(axis, sign, vec2(lo.x, hi.y))), dot(a, faceDirection(axis, sign, vec2(hi.x, lo.y)))));
    // Slack for the float error of the key's division and of acos, as GpuClusterGrid::normalCone.
    return vec4(a, acos(clamp(c, -1.0, 1.0)) + 1e-3);
}
uniform ivec2 uSize;
uniform int uTilePx;
uniform ivec3 uGrid;
uniform float uNear;
uniform float uLogSliceRatio;
uniform vec2 uTanHalf;
uniform bool uTiled;

void main() {
    uint i = gl_GlobalInvocationID.x;
    if (i >= info[0]) return;
    uint key = activeIds[i];
    activeIndex[key] = i;
    uint b = bits[key];
    if (uNormalCells > 1) cones[i] = normalCone(key % uint(uNormalCells), normalBits[key]);
    uint c = key / uint(uNormalCells);
    int tx = int(c % uint(uGrid.x));
    int ty = int((c / uint(uGrid.x)) % uint(uGrid.y));
    int slice = int(c / uint(uGrid.x * uGrid.y));
    uvec3 f = uvec3(b & 0x3ffu, (b >> 10) & 0x3ffu, (b >> 20) & 0x3ffu);
    ivec3 lo = findLSB(f);
    ivec3 hi = findMSB(f) + 1;
    float t = float(uTilePx) / 10.0;
    vec2 pxLo = vec2(tx, ty) * float(uTilePx) + vec2(lo.xy) * t;
    vec2 pxHi = vec2(tx, ty) * float(uTilePx) + vec2(hi.xy) * t;
    vec2 ndcLo = (pxLo / vec2(uSize) * 2.0 - 1.0) * uTanHalf;
    vec2 ndcHi = (pxHi / vec2(uSize) * 2.0 - 1.0) * uTanHalf;
    float d0, d1;
    if (uTiled) {
        d0 = uintBitsToFloat(zRange[2u * key]);
        d1 = uintBitsToFloat(zRange[2u * key + 1u]);
    } else {
        d0 = uNear * exp((float(slice) + float(lo.z) * 0.1) * uLogSliceRatio);
        d1 = uNear * exp((float(slice) + float(hi.z) * 0.1) * uLogSliceRatio);
    }
    // exp/log round trips and the raster's interpolation move a sample by ~1e-6 of its depth: pad so
    // the box stays conservative.
    d0 *= 1.0 - 1e-5;
    d1 *= 1.0 + 1e-5;
    vec2 a = min(ndcLo * d0, ndcLo * d1), bmax = max(ndcHi * d0, ndcHi * d1);
    // min.w: the 5D cone support (cone_support.comp's atomicMin) starts at the order-preserving bits of
    // +FLT_MAX, which read as a float are -FLT_MAX (a normal number, so the store keeps every bit).
    bounds[i] = Box(vec4(a, -d1, uNormalCells > 1 ? uintBitsToFloat(0xff7fffffu) : 0.0), vec4(bmax, -d0, 0.0));
}
