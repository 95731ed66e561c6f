// #version, PATCH_CELLS and light_volume_grid.glsl are prepended.
// Dynamic tessellation without the tessellation stages (VolumetricSettings::tessellateInCompute): one
// workgroup per grid patch writes the patch's triangles, as indices of fixed-grid vertices, into the
// patch's own slot of an index buffer, and the patch's indirect draw command; one multi-draw then draws
// every patch with light_volume.vert, the fixed grid's vertex shader. The levels are those of
// light_volume_levels.comp, read as light_volume.tesc reads them: block size s = PATCH_CELLS / level
// inside, and on each patch edge the finer spacing of the two patches that share it (the grid's border
// at full resolution, for the apex fan). A block whose sides are all single segments is two triangles
// along the fixed grid's diagonal; a block with a patch edge cut finer than itself is a fan from its
// centre (a grid vertex: s >= 2 there) to every vertex of its border. Both sides of every edge then
// cut it at the same grid vertices, which the one vertex shader places once per index: the surface is
// closed (no T-junctions), with no rounding of two stages to agree on.
// Beside each command, the eye's count (light_volume_eye.frag) gets one that draws the patch only
// where its ray may cross it (eyeRayMayCross). Level 0 (a culled patch) writes empty ones. Winding: clockwise in (i, j), as the fixed grid's
// faces (i,j) (i+1,j+1) (i+1,j), which face out of the lit volume (shared/light_volume.cpp).
layout(local_size_x = 64) in;
layout(std430, binding = 0) readonly buffer Levels { uint levels[]; };
layout(std430, binding = 1) writeonly buffer Indices { uint indices[]; };
struct DrawElementsCommand {
    uint count;
    uint instanceCount;
    uint firstIndex;
    int baseVertex;
    uint baseInstance;
};
layout(std430, binding = 2) writeonly buffer Commands { DrawElementsCommand commands[]; };
// The same commands for light_volume_eye.frag's count: only the patches around the eye's ray
// (eyeRayMayCross), no fan.
layout(std430, binding = 3) writeonly buffer EyeCommands { DrawElementsCommand eyeCommands[]; };
uniform int uPatches;

// Triangles a patch may write: its fixed-grid count, which no coarser level exceeds (a fan block of
// size s >= 2 makes at most 4 s <= 2 s^2).
const uint kCapacity = uint(2 * PATCH_CELLS * PATCH_CELLS);
shared uint sOffset[64];

// The spacing, in grid cells, of each side of block b (bottom, right, top, left): the block's own size
// inside the patch, the patch edge's where the block lies on one.
ivec4 sideSpacing(ivec2 b, int blocks, int s, ivec4 edge) {
    return ivec4(b.y == 0 ? edge.x : s, b.x == blocks - 1 ? edge.y : s, b.y == blocks - 1 ? edge.z : s, b.x == 0 ? edge.w : s);
}

uint blockTriangles(ivec4 spacing, int s) {
    ivec4 segments = ivec4(s) / spacing;
    if (segments == ivec4(1)) return 2u;
    return uint(segments.x + segments.y + segments.z + segments.w);
}

void main() {
    ivec2 patchId = ivec2(gl_WorkGroupID.xy);
    uint t = gl_LocalInvocationIndex;
    int id = patchId.y * uPatches + patchId.x;
    uint own = levels[id];
    uint first = uint(id) * kCapacity * 3u;
    if (own == 0u) {
        if (t == 0u) {
            commands[id] = DrawElementsCommand(0u, 1u, first, 0, 0u);
            eyeCommands[id] = DrawElementsCommand(0u, 1u, first, 0, 0u);
        }
        return;
    }
    int last = uPatches - 1;
    uint full = uint(PATCH_CELLS);
    uvec4 edgeLevel = uvec4(patchId.y == 0 ? full : max(own, levels[id - uPatches]),
                            patchId.x == last ? full : max(own, levels[id + 1]),
                            patchId.y == last ? full : max(own, levels[id + uPatches]),
                            patchId.x == 0 ? full : max(own, levels[id - 1]));
    ivec4 edge = ivec4(full / edgeLevel);
    int s = PATCH_CELLS / int(own);
    int blocks = int(own);
    uint blockCount = uint(blocks * blocks);
    // Thread t takes the blocks [t * per, (t + 1) * per) in row order: count, scan, write.
    uint per = (blockCount + 63u) / 64u;
    uint begin = min(t * per, blockCount), end = min(begin + per, blockCount);
    uint mine = 0u;
    for (uint k = begin; k < end; ++k) {
        ivec2 b = ivec2(int(k) % blocks, int(k) / blocks);
        mine += blockTriangles(sideSpacing(b, blocks, s, edge), s);
    }
    sOffset[t] = mine;
    barrier();
    for (uint d = 1u; d < 64u; d *= 2u) {
        uint add = t >= d ? sOffset[t - d] : 0u;
        barrier();
        sOffset[t] += add;
        barrier();
    }
    uint at = first + (sOffset[t] - mine) * 3u;
    if (t == 63u) {
        commands[id] = DrawElementsCommand(sOffset[63] * 3u, 1u, first, 0, 0u);
        eyeCommands[id] = DrawElementsCommand(eyeRayMayCross(patchId) ? sOffset[63] * 3u : 0u, 1u, first, 0, 0u);
    }

    ivec2 origin = patchId * PATCH_CELLS;
    int n = uGridSize;
    for (uint k = begin; k < end; ++k) {
        ivec2 b = ivec2(int(k) % blocks, int(k) / blocks);
        ivec2 lo = origin + b * s;
        ivec4 spacing = sideSpacing(b, blocks, s, edge);
        if (ivec4(s) / spacing == ivec4(1)) {
            uint a = uint(lo.y * n + lo.x), bb = a + uint(s), c = a + uint(s * n), d = c + uint(s);
            indices[at + 0u] = a;
            indices[at + 1u] = d;
            indices[at + 2u] = bb;
            indices[at + 3u] = a;
            indices[at + 4u] = c;
            indices[at + 5u] = d;
            at += 6u;
            continue;
        }
        uint centre = uint((lo.y + s / 2) * n + lo.x + s / 2);
        // The border walked counter-clockwise from the lower corner, each step (p -> q) one triangle
        // (centre, q, p): clockwise.
        const ivec2 kCorner[4] = ivec2[4](ivec2(0, 0), ivec2(1, 0), ivec2(1, 1), ivec2(0, 1));
        const ivec2 kStep[4] = ivec2[4](ivec2(1, 0), ivec2(0, 1), ivec2(-1, 0), ivec2(0, -1));
        for (int side = 0; side < 4; ++side) {
            ivec2 p = lo + kCorner[side] * s;
            ivec2 step = kStep[side] * spacing[side];
            for (int m = 0; m < s / spacing[side]; ++m) {
                ivec2 q = p + step;
                indices[at + 0u] = centre;
                indices[at + 1u] = uint(q.y * n + q.x);
                indices[at + 2u] = uint(p.y * n + p.x);
                at += 3u;
                p = q;
            }
        }
    }
}
