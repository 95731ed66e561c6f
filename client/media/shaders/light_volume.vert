// #version and light_volume_grid.glsl are prepended.
// Paper II (thesis §3.1): the closed polygonal volume of lit space, generated from the shadow map with
// no vertex buffer. Vertex ids 0 .. N*N-1 are the grid (light_volume_grid.glsl), vertex id N*N is the
// apex at the light: the index buffer fans it to the rim, which closes the volume (it is star-shaped
// around the light, so the grid plus the fan is a closed surface that every ray from the light leaves
// once). The fixed grid only: with dynamic tessellation light_volume.tese places grid and fan.
uniform mat4 uClipFromWorld;
// Captured by VolumetricRenderer::captureLightVolume (transform feedback), unused otherwise.
layout(xfb_buffer = 0, xfb_offset = 0, xfb_stride = 12) out vec3 vWorld;

void main() {
    int n = uGridSize;
    vec3 p = uLightPosition;
    if (gl_VertexID < n * n) {
        bool unoccluded;
        p = lightVolumeGridVertex(ivec2(gl_VertexID % n, gl_VertexID / n), unoccluded);
    }
    vWorld = p;
    gl_Position = uClipFromWorld * vec4(p, 1.0);
}
