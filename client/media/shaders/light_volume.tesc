// #version, PATCH_CELLS and light_volume_grid.glsl are prepended.
// Tessellation levels of one light-volume patch. Patches 0 .. P^2-1 (id = y * P + x) cover
// the grid, with levels from light_volume_levels.comp: the patch's own level inside, and on each edge
// the larger of the two patches that share it, so both sides cut the edge at the same grid vertices,
// which light_volume.tese places with the same arithmetic: the surface stays closed (no T-junctions).
// Level 0 marks a patch the level pass culled (off screen): it draws nothing, and its neighbours' shared
// edges keep their own level.
// Patches P^2 .. P^2+4P-1 are the fan that closes the volume at the light: one per PATCH_CELLS edges of
// the grid's border, whose edge v = 0 is that stretch of the border (light_volume.tese puts the rest at
// the apex). The border keeps every grid vertex on both sides. The fan is tessellated too, not drawn
// from an index buffer by the vertex shader: another stage may round the same arithmetic differently
// (a texel boundary then moves a vertex), and a fan that misses the border by one ulp leaks.
// uEyeRayOnly: the draw of light_volume_eye.frag's count, which needs only the grid patches around the
// eye's ray (eyeRayMayCross): the others, and the fan, are discarded.
layout(vertices = 1) out;
layout(std430, binding = 0) readonly buffer Levels { uint levels[]; };
uniform int uPatches;  // P, grid patches along each side
uniform bool uEyeRayOnly;
flat in int vPatch[];     // the patch's id (light_volume_patch.vert)
patch out int tePatch;

float levelAt(ivec2 p) { return float(levels[p.y * uPatches + p.x]); }

void main() {
    float full = float(PATCH_CELLS);
    int id = vPatch[0];
    tePatch = id;
    int gridPatches = uPatches * uPatches;
    if (uEyeRayOnly && (id >= gridPatches || !eyeRayMayCross(ivec2(id % uPatches, id / uPatches)))) {
        for (int e = 0; e < 4; ++e) gl_TessLevelOuter[e] = 0.0;
        gl_TessLevelInner[0] = 0.0;
        gl_TessLevelInner[1] = 0.0;
        return;
    }
    if (id >= gridPatches) {
        gl_TessLevelOuter[0] = 1.0;
        gl_TessLevelOuter[1] = full;
        gl_TessLevelOuter[2] = 1.0;
        gl_TessLevelOuter[3] = 1.0;
        gl_TessLevelInner[0] = 1.0;
        gl_TessLevelInner[1] = 1.0;
        return;
    }
    ivec2 p = ivec2(id % uPatches, id / uPatches);
    float own = levelAt(p);
    if (own == 0.0) {
        // culled (light_volume_levels.comp): outer level 0 discards the patch
        for (int e = 0; e < 4; ++e) gl_TessLevelOuter[e] = 0.0;
        gl_TessLevelInner[0] = 0.0;
        gl_TessLevelInner[1] = 0.0;
        return;
    }
    int last = uPatches - 1;
    // quads: outer[0] is the edge u = 0, [1] v = 0, [2] u = 1, [3] v = 1 (u along x, v along y)
    gl_TessLevelOuter[0] = p.x == 0 ? full : max(own, levelAt(p - ivec2(1, 0)));
    gl_TessLevelOuter[1] = p.y == 0 ? full : max(own, levelAt(p - ivec2(0, 1)));
    gl_TessLevelOuter[2] = p.x == last ? full : max(own, levelAt(p + ivec2(1, 0)));
    gl_TessLevelOuter[3] = p.y == last ? full : max(own, levelAt(p + ivec2(0, 1)));
    gl_TessLevelInner[0] = own;
    gl_TessLevelInner[1] = own;
}
