#version 450 core
// Dynamic tessellation of the light volume (thesis §3.1: "for high-resolution shadow maps, a dynamic
// tessellation scheme which reduces the amount of geometry"): one patch per PATCH_CELLS^2 cells of the
// grid, drawn as GL_PATCHES of one vertex without attributes; light_volume.tesc reads the patch's level
// and light_volume.tese places its vertices. The patch's id travels from gl_VertexID: gl_PrimitiveID
// would do on most drivers, but Mesa's llvmpipe (CI) numbers tessellated patches wrongly.
flat out int vPatch;
void main() { vPatch = gl_VertexID; }
