#version 450 core
// Paper II (thesis §3.1): the closed polygonal volume of lit space, generated from the shadow map with
// no vertex buffer. Vertex ids 0 .. N*N-1 form an N x N grid over the square [-1, 1]^2, mapped onto
// the unit disk (Shirley-Chiu concentric map, so the square's border lands on the cone's rim) and from
// there onto directions inside the spot's cone; each vertex is pushed out along its direction to the
// shadow-map distance (or to uFarDistance where nothing occludes). Vertex id N*N is the apex at the
// light: the index buffer fans it to the rim, which closes the volume (it is star-shaped around the
// light, so the grid plus the fan is a closed surface that every ray from the light leaves once).
uniform sampler2D uShadowDistance;  // R32F radial distance, NEAREST
uniform int uGridSize;              // N
uniform vec3 uLightPosition;
uniform vec3 uLightAxis;
uniform vec3 uLightU;
uniform vec3 uLightV;
uniform float uTanOuter;
uniform float uFarDistance;
uniform float uShadowBias;  // relative; keeps the boundary just behind lit surfaces (depth clamp does the rest)
uniform mat4 uClipFromWorld;
out vec3 vWorld;

const float kQuarterPi = 0.78539816339744831;

vec2 concentricDisk(vec2 s) {
    if (s.x == 0.0 && s.y == 0.0) return vec2(0.0);
    float r, phi;
    if (abs(s.x) > abs(s.y)) {
        r = s.x;
        phi = kQuarterPi * (s.y / s.x);
    } else {
        r = s.y;
        phi = 2.0 * kQuarterPi - kQuarterPi * (s.x / s.y);
    }
    return r * vec2(cos(phi), sin(phi));
}

void main() {
    int n = uGridSize;
    vec3 p = uLightPosition;
    if (gl_VertexID < n * n) {
        ivec2 ij = ivec2(gl_VertexID % n, gl_VertexID / n);
        vec2 disk = concentricDisk(vec2(ij) / float(n - 1) * 2.0 - 1.0);
        vec3 dir = normalize(uLightAxis + uTanOuter * (disk.x * uLightU + disk.y * uLightV));
        // The shadow map's projection makes its NDC equal the disk point (see volumetric_renderer.cpp).
        ivec2 size = textureSize(uShadowDistance, 0);
        ivec2 texel = clamp(ivec2((disk * 0.5 + 0.5) * vec2(size)), ivec2(0), size - 1);
        float dist = texelFetch(uShadowDistance, texel, 0).r;
        p = uLightPosition + dir * min(dist * (1.0 + uShadowBias), uFarDistance);
    }
    vWorld = p;
    gl_Position = uClipFromWorld * vec4(p, 1.0);
}
