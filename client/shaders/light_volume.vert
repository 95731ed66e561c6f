#version 300 es
// Paper II (thesis §3.1) on ES 3.0: the closed polygonal volume of lit space of one spot light, built
// from its shadow map with no vertex buffer, as client/media/shaders/light_volume.vert does on GL 4.5
// (see there for the grid, the concentric disk map and the apex fan; the index buffer is the same, from
// client/gl/es3_light_volumes.cpp). What ES 3.0 changes: the shadow map is a depth texture holding
// distance / uShadowMaxDistance (distance.frag), and there is no GL_DEPTH_CLAMP, so clip z is set to 0
// instead: every point in front of the eye plane then lies between the near and far planes and keeps
// its fragment (a boundary closer than the near plane still counts), while the x and y planes still
// clip at the eye plane. Window depth is unused: the pass runs without a depth test.
precision highp float;
precision highp int;
precision highp sampler2D;

uniform sampler2D uShadowDistance;  // DEPTH_COMPONENT32F: radial distance / uShadowMaxDistance, NEAREST
uniform float uShadowMaxDistance;
uniform int uGridSize;              // N
uniform vec3 uLightPosition;
uniform vec3 uLightAxis;
uniform vec3 uLightU;
uniform vec3 uLightV;
uniform float uTanOuter;
uniform float uFarDistance;
uniform float uShadowBias;  // relative; keeps the boundary just behind lit surfaces (the scene-distance clamp does the rest)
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
        // The shadow map's projection makes its NDC equal the disk point (es3_light_volumes.cpp).
        ivec2 size = textureSize(uShadowDistance, 0);
        ivec2 texel = clamp(ivec2((disk * 0.5 + 0.5) * vec2(size)), ivec2(0), size - 1);
        float depth = texelFetch(uShadowDistance, texel, 0).r;
        float dist = depth < 1.0 ? depth * uShadowMaxDistance : 1e30;
        p = uLightPosition + dir * min(dist * (1.0 + uShadowBias), uFarDistance);
    }
    vWorld = p;
    vec4 clip = uClipFromWorld * vec4(p, 1.0);
    gl_Position = vec4(clip.xy, 0.0, clip.w);
}
