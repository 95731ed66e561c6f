#version 300 es
// Clustered forward shading (thesis §4.2, Paper V; DESIGN.md "Clustering", es3 path). Each fragment
// finds its cluster from gl_FragCoord and its view depth with shared/cluster.h's formulas (keep the two
// in step), reads (offset, count) from an RG32UI texture and loops that many light numbers from an
// R32UI texture, after the global list (directional lights) at indices [0, uGlobalCount). The tiled
// baseline uses this shader too: one cascade of one slice, so the cluster is the screen tile.
// The light model is forward.frag's (shared/light.h), line for line.
precision highp float;
precision highp int;
precision highp sampler2D;
precision highp usampler2D;

// Light texture layout (client/gl/light_texture.h): 4 RGBA32F texels per light, kLightsPerRow per row.
//   t0 = position.xyz, range    t1 = direction.xyz, type    t2 = intensity.rgb, cosOuter
//   t3 = cosInner, minDistance, 0, 0
const int kLightsPerRow = 512;
// Both integer textures are 2048 texels wide, the smallest GL_MAX_TEXTURE_SIZE ES 3.0 guarantees
// (client/gl/clustered_textures.h).
const uint kIntTextureWidth = 2048u;
const int kMaxCascades = 8;  // shared/cluster.h kMaxCascades
const float kTypePoint = 0.0;
const float kTypeSpot = 1.0;
const float kTypeDirectional = 2.0;
const float kPi = 3.14159265358979;

uniform sampler2D uLights;
uniform usampler2D uClusterRanges;  // RG32UI: offset, count
uniform usampler2D uLightIndices;   // R32UI: light number
uniform int uGlobalCount;
uniform int uCascadeCount;
uniform float uCascadeDepthBegin[kMaxCascades];
uniform float uCascadeDepthEnd[kMaxCascades];
uniform float uCascadeInvLogRatio[kMaxCascades];  // 1 / ln(slice depth ratio), 0 for one slice
uniform int uCascadeSlices[kMaxCascades];
uniform int uCascadeTilePx[kMaxCascades];
uniform int uCascadeTilesX[kMaxCascades];
uniform int uCascadeTilesY[kMaxCascades];
uniform int uCascadeFirst[kMaxCascades];

uniform vec3 uCameraPosition;
uniform vec3 uAmbient;        // fallback term while no server lights are known
uniform float uExposure;
uniform bool uDisplayOutput;  // true: the target is 8-bit, so tone-map here
// 0: radiance. 1: heat map of lights evaluated per pixel (display colours, uHeatmapMax = red).
// 2: raw counts for measurement: R = lights evaluated, G = lights contributing (irradiance > 0).
uniform int uOutputMode;
uniform float uHeatmapMax;
// Participating medium (thesis §3, Paper II; client/gl/es3_light_volumes.h), radiance output only:
// L = L_d exp(-beta t) + L_a, with t the distance to the eye and L_a the light volumes' airlight of
// this pixel, before tone mapping.
uniform bool uHasMedium;
uniform vec3 uExtinction;  // beta [1/m]
uniform sampler2D uAirlight;

in vec3 vWorldPosition;
in vec3 vNormal;
in vec3 vAlbedo;
in float vViewDepth;

layout(location = 0) out vec4 fragColor;

vec4 lightTexel(int light, int k) {
    return texelFetch(uLights, ivec2((light % kLightsPerRow) * 4 + k, light / kLightsPerRow), 0);
}

vec3 irradiance(int i, vec3 p, vec3 n) {
    vec4 t0 = lightTexel(i, 0);
    vec4 t1 = lightTexel(i, 1);
    vec4 t2 = lightTexel(i, 2);
    if (t1.w == kTypeDirectional) return t2.rgb * max(0.0, dot(n, -t1.xyz));
    vec3 toLight = t0.xyz - p;
    float d = length(toLight);
    if (d >= t0.w || d <= 0.0) return vec3(0.0);
    vec4 t3 = lightTexel(i, 3);
    vec3 l = toLight / d;
    float x = d / t0.w;
    float x2 = x * x;
    float window = clamp(1.0 - x2 * x2, 0.0, 1.0);
    float dc = max(d, t3.y);
    float falloff = window * window / (dc * dc);
    float lobe = 1.0;
    float cosEmit = dot(-l, t1.xyz);
    if (t1.w == kTypeSpot) {
        float t = clamp((cosEmit - t2.w) / max(t3.x - t2.w, 1e-4), 0.0, 1.0);
        lobe = t * t;
    } else if (t1.w != kTypePoint) {
        lobe = max(0.0, cosEmit);  // VPL: cosine lobe around its surface normal
    }
    return t2.rgb * (lobe * max(0.0, dot(n, l)) * falloff);
}

vec3 toneMap(vec3 c) {
    c = max(c * uExposure, vec3(0.0));
    float peak = max(c.r, max(c.g, c.b));
    if (peak > 0.0) c *= (peak / (1.0 + peak)) / peak;
    vec3 lo = 12.92 * c;
    vec3 hi = 1.055 * pow(c, vec3(1.0 / 2.4)) - 0.055;
    return mix(hi, lo, vec3(lessThanEqual(c, vec3(0.0031308))));
}

// Blue (0) - cyan - green - yellow - red (uHeatmapMax and above); black for no light at all.
vec3 heat(float count) {
    if (count <= 0.0) return vec3(0.0);
    float t = clamp(count / uHeatmapMax, 0.0, 1.0) * 4.0;
    vec3 c = t < 1.0 ? mix(vec3(0.0, 0.0, 1.0), vec3(0.0, 1.0, 1.0), t)
           : t < 2.0 ? mix(vec3(0.0, 1.0, 1.0), vec3(0.0, 1.0, 0.0), t - 1.0)
           : t < 3.0 ? mix(vec3(0.0, 1.0, 0.0), vec3(1.0, 1.0, 0.0), t - 2.0)
                     : mix(vec3(1.0, 1.0, 0.0), vec3(1.0, 0.0, 0.0), t - 3.0);
    return c;
}

uint clusterOfFragment() {
    float depth = vViewDepth;
    int c = uCascadeCount - 1;
    for (int i = kMaxCascades - 2; i >= 0; --i)
        if (i < uCascadeCount - 1 && depth < uCascadeDepthEnd[i]) c = i;
    int slice = 0;
    if (uCascadeSlices[c] > 1 && depth > uCascadeDepthBegin[c])
        slice = clamp(int(floor(log(depth / uCascadeDepthBegin[c]) * uCascadeInvLogRatio[c])), 0, uCascadeSlices[c] - 1);
    int tx = min(int(gl_FragCoord.x) / uCascadeTilePx[c], uCascadeTilesX[c] - 1);
    int ty = min(int(gl_FragCoord.y) / uCascadeTilePx[c], uCascadeTilesY[c] - 1);
    return uint(uCascadeFirst[c] + (slice * uCascadeTilesY[c] + ty) * uCascadeTilesX[c] + tx);
}

uint lightIndex(uint k) {
    return texelFetch(uLightIndices, ivec2(int(k % kIntTextureWidth), int(k / kIntTextureWidth)), 0).r;
}

void main() {
    vec3 n = normalize(vNormal);
    // Surfaces are two-sided, as in the server's light transport.
    if (dot(n, uCameraPosition - vWorldPosition) < 0.0) n = -n;
    vec3 e = vec3(0.0);
    float evaluated = 0.0;
    float contributing = 0.0;
    // Mesa's llvmpipe ends a shader invocation's loops after 65535 iterations in all (its guard against
    // endless loops): brute force through the global list holds at most that many lights there, while
    // cluster lists stay far shorter. GPUs have no such limit.
    for (int g = 0; g < uGlobalCount; ++g) {
        vec3 c = irradiance(int(lightIndex(uint(g))), vWorldPosition, n);
        e += c;
        evaluated += 1.0;
        contributing += max(c.r, max(c.g, c.b)) > 0.0 ? 1.0 : 0.0;
    }
    uint cluster = clusterOfFragment();
    uvec2 range = texelFetch(uClusterRanges, ivec2(int(cluster % kIntTextureWidth), int(cluster / kIntTextureWidth)), 0).rg;
    for (uint k = 0u; k < range.y; ++k) {
        vec3 c = irradiance(int(lightIndex(range.x + k)), vWorldPosition, n);
        e += c;
        evaluated += 1.0;
        contributing += max(c.r, max(c.g, c.b)) > 0.0 ? 1.0 : 0.0;
    }
    if (uOutputMode == 1) {
        fragColor = vec4(heat(evaluated), 1.0);
        return;
    }
    if (uOutputMode == 2) {
        fragColor = vec4(evaluated, contributing, 0.0, 1.0);
        return;
    }
    vec3 radiance = vAlbedo * (e / kPi + uAmbient);
    if (uHasMedium)
        radiance = radiance * exp(-uExtinction * length(vWorldPosition - uCameraPosition)) +
                   texelFetch(uAirlight, ivec2(gl_FragCoord.xy), 0).rgb;
    fragColor = vec4(uDisplayOutput ? toneMap(radiance) : radiance, 1.0);
}
