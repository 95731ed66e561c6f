// #version, PATCH_CELLS and light_volume_grid.glsl are prepended.
// Places the vertices of one tessellated light-volume patch (light_volume.tesc). Grid patches: every
// level is a power of two dividing PATCH_CELLS, so with equal spacing each (u, v) lands on a grid vertex,
// and that vertex gets exactly the position the fixed grid gives it. cw: the fixed grid winds its faces
// (i,j) (i+1,j+1) (i+1,j), clockwise in (u, v) = (i, j), which makes them face out of the lit volume
// (shared/light_volume.cpp). Fan patches: v = 0 runs along a stretch of the border, everything else is
// the apex (the extra vertices there make zero-area triangles); each side's (u, v) is a rotation of the
// grid's (i, j) with v pointing out of the square, so the same cw winding faces out there too.
layout(quads, equal_spacing, cw) in;
uniform int uPatches;
uniform mat4 uClipFromWorld;
patch in int tePatch;  // the patch's id (light_volume.tesc)
// Captured by VolumetricRenderer::captureLightVolume (transform feedback), unused otherwise.
layout(xfb_buffer = 0, xfb_offset = 0, xfb_stride = 12) out vec3 vWorld;

void main() {
    int gridPatches = uPatches * uPatches;
    int k = int(round(gl_TessCoord.x * float(PATCH_CELLS)));
    if (tePatch < gridPatches) {
        ivec2 p = ivec2(tePatch % uPatches, tePatch / uPatches);
        ivec2 ij = p * PATCH_CELLS + ivec2(k, int(round(gl_TessCoord.y * float(PATCH_CELLS))));
        bool unoccluded;
        vWorld = lightVolumeGridVertex(ij, unoccluded);
    } else if (gl_TessCoord.y > 0.0) {
        vWorld = uLightPosition;
    } else {
        int fan = tePatch - gridPatches;
        int side = fan / uPatches;
        int first = (fan % uPatches) * PATCH_CELLS;
        int last = uGridSize - 1;
        ivec2 ij;
        if (side == 0) ij = ivec2(first + PATCH_CELLS - k, 0);         // bottom: u runs to -i
        else if (side == 1) ij = ivec2(last, first + PATCH_CELLS - k);  // right: u runs to -j
        else if (side == 2) ij = ivec2(first + k, last);                // top: u runs to +i
        else ij = ivec2(0, first + k);                                  // left: u runs to +j
        bool unoccluded;
        vWorld = lightVolumeGridVertex(ij, unoccluded);
    }
    gl_Position = uClipFromWorld * vec4(vWorld, 1.0);
}
