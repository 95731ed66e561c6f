#version 450 core
// Keys pass (Paper IV §4.1, thesis §5.1): per view sample, its cluster from the screen tile and the
// exponential depth slice, and its cell in the cluster's 10x10x10 grid as three one-hot 10-bit fields
// merged into the cluster's 32-bit word with atomicOr. A non-zero word flags the cluster active, so the
// same dense array feeds the compaction. Tiled mode (one slice) also keeps the min/max sample depth.
// 5D (Olsson, Billeter, Assarsson 2012): the key also holds the cube-face cell of the view-space
// normal, key = spatial cluster * cells + cell. With the page table the sample's page is flagged too.
layout(local_size_x = 8, local_size_y = 8) in;

layout(binding = 0) uniform sampler2D uPositionDepth;
layout(binding = 1) uniform sampler2D uNormal;
uniform vec2 uNormalDecode;  // n = stored * x + y (ClusteredDeferredRenderer::setNormalDecode)
// A float G-buffer holds the unit normal itself (x = 1); a UNORM one n/2 + 1/2, renormalised after.
vec3 storedNormal(ivec2 q) {
    vec3 n = texelFetch(uNormal, q, 0).xyz;
    return uNormalDecode.x == 1.0 ? n : normalize(n * uNormalDecode.x + uNormalDecode.y);
}
layout(std430, binding = 0) buffer Bits { uint bits[]; };
layout(std430, binding = 1) buffer ZRange { uint zRange[]; };  // per cluster: min, max depth bits
layout(std430, binding = 2) writeonly buffer PixelClusters { uint pixelCluster[]; };
layout(std430, binding = 3) writeonly buffer PageFlags { uint pageFlags[]; };
layout(std430, binding = 4) buffer NormalBits { uint normalBits[]; };  // 5D: per cluster, see normalCellOf

uniform ivec2 uSize;
uniform int uTilePx;
uniform ivec3 uGrid;  // tilesX, tilesY, slices
uniform float uNear;
uniform float uInvLogSliceRatio;
uniform bool uTiled;
uniform int uNormalGrid;  // 5D: cells per cube-face edge; 0: 3D
uniform mat3 uViewRotation;
uniform bool uPageTable;
uniform uint uPageClusters;

// 5D: the cube-face cell of unit normal n, as GpuClusterGrid::normalCellOf (the largest component picks
// the face, ties to the lower axis; the other two divided by it pick the cell). Also in transparent_flag.frag.
// `sub` gets the normal's place inside the cell as two one-hot 16-bit fields (u low, v high): Paper IV's
// explicit normal cone, merged with atomicOr like §5.1's position bits.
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
    uint sub = 0u;
    if (uNormalGrid > 0) {
        vec3 n = uViewRotation * storedNormal(p);
        cluster = cluster * uint(6 * uNormalGrid * uNormalGrid) + normalCellOf(n, uNormalGrid, sub);
        atomicOr(normalBits[cluster], sub);
    }
    // Only a write of 1: no atomic needed, any of the racing writes does.
    if (uPageTable) pageFlags[cluster / uPageClusters] = 1u;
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
