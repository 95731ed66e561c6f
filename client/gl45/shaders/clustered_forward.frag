#version 450 core
// Clustered forward shading (Paper IV §4.1, "forward" variant): the geometry is drawn a second time
// with depth test EQUAL against the G-buffer pass, so each pixel shades only its visible sample, with
// the light list of the cluster the Keys pass found for that pixel. Same light model as
// deferred_shade.comp and client/shaders/forward.frag.
layout(early_fragment_tests) in;

struct PackedLight { vec4 t0; vec4 t1; vec4 t2; vec4 t3; };
layout(std430, binding = 0) readonly buffer Lights { PackedLight lights[]; };
layout(std430, binding = 1) readonly buffer GlobalIndex { uint globalIndex[]; };
layout(std430, binding = 2) readonly buffer PixelClusters { uint pixelCluster[]; };
layout(std430, binding = 3) readonly buffer ActiveIndex { uint activeIndex[]; };
layout(std430, binding = 4) readonly buffer Counts { uint counts[]; };
layout(std430, binding = 5) readonly buffer Offsets { uint offsets[]; };
layout(std430, binding = 6) readonly buffer Lists { uint lists[]; };

uniform int uWidth;
uniform uint uGlobalCount;
uniform vec3 uAmbient;
uniform vec3 uCameraPosition;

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

void main() {
    vec3 n = normalize(vNormal);
    if (dot(n, uCameraPosition - vWorldPosition) < 0.0) n = -n;
    ivec2 px = ivec2(gl_FragCoord.xy);
    uint a = activeIndex[pixelCluster[px.y * uWidth + px.x]];
    uint first = offsets[a];
    uint count = counts[a];
    vec3 e = vec3(0.0);
    for (uint k = 0u; k < uGlobalCount + count; ++k) {
        uint index = k < uGlobalCount ? globalIndex[k] : lists[first + k - uGlobalCount];
        e += irradiance(lights[index], vWorldPosition, n);
    }
    fragColor = vec4(vAlbedo * (e / kPi + uAmbient), 1.0);
}
