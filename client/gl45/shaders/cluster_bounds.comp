#version 450 core
// Bounds pass (thesis §5.1): the explicit view-space box of each active cluster from its 10^3
// occupancy bits: the lowest and highest set bit of each 10-bit field (findLSB / findMSB) select the
// sub-range of the tile's pixels and of the slice's depths that holds samples. Also writes the dense
// cluster -> active index map the Shade pass looks lists up with.
layout(local_size_x = 64) in;

layout(std430, binding = 0) readonly buffer Bits { uint bits[]; };
layout(std430, binding = 1) readonly buffer ZRange { uint zRange[]; };
layout(std430, binding = 2) readonly buffer Active { uint activeIds[]; };
layout(std430, binding = 3) writeonly buffer ActiveIndex { uint activeIndex[]; };
struct Box { vec4 lo; vec4 hi; };
layout(std430, binding = 4) writeonly buffer Bounds { Box bounds[]; };

uniform uint uActiveCount;
uniform ivec2 uSize;
uniform int uTilePx;
uniform ivec3 uGrid;
uniform float uNear;
uniform float uLogSliceRatio;
uniform vec2 uTanHalf;
uniform bool uTiled;

void main() {
    uint i = gl_GlobalInvocationID.x;
    if (i >= uActiveCount) return;
    uint c = activeIds[i];
    activeIndex[c] = i;
    uint b = bits[c];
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
        d0 = uintBitsToFloat(zRange[2u * c]);
        d1 = uintBitsToFloat(zRange[2u * c + 1u]);
    } else {
        d0 = uNear * exp((float(slice) + float(lo.z) * 0.1) * uLogSliceRatio);
        d1 = uNear * exp((float(slice) + float(hi.z) * 0.1) * uLogSliceRatio);
    }
    // exp/log round trips and the raster's interpolation move a sample by ~1e-6 of its depth: pad so
    // the box stays conservative.
    d0 *= 1.0 - 1e-5;
    d1 *= 1.0 + 1e-5;
    vec2 a = min(ndcLo * d0, ndcLo * d1), bmax = max(ndcHi * d0, ndcHi * d1);
    bounds[i] = Box(vec4(a, -d1, 0.0), vec4(bmax, -d0, 0.0));
}
