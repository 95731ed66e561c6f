#version 450 core
// Transparent surfaces, shaded forward over the opaque image (Paper IV §4.1: clustered forward shading
// handles transparency because the lists are per cluster, not per pixel): each fragment finds the
// cluster transparent_flag.frag flagged for it, shades with that cluster's list (every light in brute
// mode) and the light model of deferred_shade.comp, and is blended with uOpacity.
layout(early_fragment_tests) in;

struct PackedLight { vec4 t0; vec4 t1; vec4 t2; vec4 t3; };
layout(std430, binding = 0) readonly buffer Lights { PackedLight lights[]; };
layout(std430, binding = 1) readonly buffer GlobalIndex { uint globalIndex[]; };
layout(std430, binding = 3) readonly buffer ActiveIndex { uint activeIndex[]; };
layout(std430, binding = 4) readonly buffer Counts { uint counts[]; };
layout(std430, binding = 5) readonly buffer Offsets { uint offsets[]; };
layout(std430, binding = 6) readonly buffer Lists { uint lists[]; };

uniform mat4 uViewFromWorld;
uniform vec3 uCameraPosition;
uniform int uTilePx;
uniform ivec3 uGrid;
uniform float uNear;
uniform float uInvLogSliceRatio;
uniform bool uTiled;
uniform int uNormalGrid;
uniform mat3 uViewRotation;
uniform bool uBrute;
uniform uint uLightCount;
uniform uint uGlobalCount;
uniform vec3 uAmbient;
uniform float uOpacity;

in vec3 vWorldPosition;
in vec3 vNormal;
in vec3 vAlbedo;

layout(location = 0) out vec4 fragColor;

const float kTypePoint = 0.0;
const float kTypeSpot = 1.0;
const float kTypeDirectional = 2.0;
const float kPi = 3.14159265358979;

vec3 irradiance(PackedLight L, vec3 p, vec3 n) {
    if (L.t1.w == kTypeDirectional) return L.t2.rgb * max(0.0, dot(n, -L.t1.xyz));
    vec3 toLight = L.t0.xyz - p;
    float d = length(toLight);
    if (d >= L.t0.w || d <= 0.0) return vec3(0.0);
    vec3 l = toLight / d;
    float x = d / L.t0.w;
    float x2 = x * x;
    float window = clamp(1.0 - x2 * x2, 0.0, 1.0);
    float dc = max(d, L.t3.y);
    float falloff = window * window / (dc * dc);
    float lobe = 1.0;
    float cosEmit = dot(-l, L.t1.xyz);
    if (L.t1.w == kTypeSpot) {
        float t = clamp((cosEmit - L.t2.w) / max(L.t3.x - L.t2.w, 1e-4), 0.0, 1.0);
        lobe = t * t;
    } else if (L.t1.w != kTypePoint) {
        lobe = max(0.0, cosEmit);
    }
    return L.t2.rgb * (lobe * max(0.0, dot(n, l)) * falloff);
}

// As cluster_keys.comp.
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
    precise vec3 n = normalize(vNormal);
    if (dot(n, uCameraPosition - vWorldPosition) < 0.0) n = -n;
    uint first = 0u, count = uLightCount;
    if (!uBrute) {
        // The key exactly as transparent_flag.frag computed it for this fragment.
        ivec2 p = ivec2(gl_FragCoord.xy);
        // precise: the flag and the shade programs must compute the same key bit for bit (no contraction).
    precise float depth = max(-(uViewFromWorld * vec4(vWorldPosition, 1.0)).z, 1e-30);
        ivec2 tile = p / uTilePx;
        int slice = uTiled ? 0 : clamp(int(log(max(depth, uNear) / uNear) * uInvLogSliceRatio), 0, uGrid.z - 1);
        uint cluster = uint((slice * uGrid.y + tile.y) * uGrid.x + tile.x);
        if (uNormalGrid > 0) {
            precise vec3 viewNormal = uViewRotation * n;
            uint sub;
            cluster = cluster * uint(6 * uNormalGrid * uNormalGrid) + normalCellOf(viewNormal, uNormalGrid, sub);
        }
        uint a = activeIndex[cluster];
        first = offsets[a];
        count = counts[a];
    }
    vec3 e = vec3(0.0);
    for (uint k = 0u; k < uGlobalCount + count; ++k) {
        uint index = k < uGlobalCount ? globalIndex[k] : (uBrute ? k - uGlobalCount : lists[first + k - uGlobalCount]);
        if (uBrute && k >= uGlobalCount && lights[index].t1.w == kTypeDirectional) continue;
        e += irradiance(lights[index], vWorldPosition, n);
    }
    fragColor = vec4(vAlbedo * (e / kPi + uAmbient), uOpacity);
}
