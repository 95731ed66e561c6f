#version 450 core
// Keys pass (Paper IV §4.1, thesis §5.1): per view sample, its cluster from the screen tile and the
// exponential depth slice, and its cell in the cluster's 10x10x10 grid as three one-hot 10-bit fields
// merged into the cluster's 32-bit word with atomicOr. A non-zero word flags the cluster active, so the
// same dense array feeds the compaction. Tiled mode (one slice) also keeps the min/max sample depth.
layout(local_size_x = 8, local_size_y = 8) in;

layout(binding = 0) uniform sampler2D uPositionDepth;
layout(std430, binding = 0) buffer Bits { uint bits[]; };
layout(std430, binding = 1) buffer ZRange { uint zRange[]; };  // per cluster: min, max depth bits
layout(std430, binding = 2) writeonly buffer PixelClusters { uint pixelCluster[]; };

uniform ivec2 uSize;
uniform int uTilePx;
uniform ivec3 uGrid;  // tilesX, tilesY, slices
uniform float uNear;
uniform float uInvLogSliceRatio;
uniform bool uTiled;

void main() {
    ivec2 p = ivec2(gl_GlobalInvocationID.xy);
    if (p.x >= uSize.x || p.y >= uSize.y) return;
    float depth = texelFetch(uPositionDepth, p, 0).w;
    uint index = uint(p.y * uSize.x + p.x);
    if (depth <= 0.0) {
        pixelCluster[index] = 0xffffffffu;
        return;
    }
    ivec2 tile = p / uTilePx;
    int slice = 0;
    float fz = 0.0;
    if (!uTiled) {
        float s = log(max(depth, uNear) / uNear) * uInvLogSliceRatio;
        slice = clamp(int(s), 0, uGrid.z - 1);
        fz = clamp(s - float(slice), 0.0, 0.999999);
    }
    uint cluster = uint((slice * uGrid.y + tile.y) * uGrid.x + tile.x);
    pixelCluster[index] = cluster;
    // §5.1: the sample's cell in the cluster's 10^3 grid (x, y from the pixel inside its tile, z from the
    // position inside its slice on the same log scale the slice uses).
    ivec2 cell = ((p - tile * uTilePx) * 10 + 5) / uTilePx;
    cell = clamp(cell, ivec2(0), ivec2(9));
    int cz = min(int(fz * 10.0), 9);
    atomicOr(bits[cluster], (1u << uint(cell.x)) | (1u << uint(10 + cell.y)) | (1u << uint(20 + cz)));
    if (uTiled) {
        atomicMin(zRange[2u * cluster], floatBitsToUint(depth));
        atomicMax(zRange[2u * cluster + 1u], floatBitsToUint(depth));
    }
}
