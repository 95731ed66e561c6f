#version 450 core
// Shade pass of the deferred path: per sample, the lights of its cluster's list (clustered and tiled)
// or every light (brute force), with the light model of shared/light.h as client/shaders/forward.frag
// writes it: windowed 1/d^2 falloff, smooth spot cone, cosine-lobe VPLs, diffuse surfaces.
// uCounting replaces the image by per-workgroup counts: samples, lights evaluated, and lights that reach
// the sample (shared/cluster.h's lightReaches), the lighting-computation figures.
layout(local_size_x = 8, local_size_y = 8) in;

struct PackedLight { vec4 t0; vec4 t1; vec4 t2; vec4 t3; };  // pos, range | dir, type | rgb, cosOuter | cosInner, minDistance
layout(binding = 0) uniform sampler2D uPositionDepth;
layout(binding = 1) uniform sampler2D uNormal;
uniform vec2 uNormalDecode;  // n = stored * x + y (ClusteredDeferredRenderer::setNormalDecode)
// A float G-buffer holds the unit normal itself (x = 1); a UNORM one n/2 + 1/2, renormalised after.
vec3 storedNormal(ivec2 q) {
    vec3 n = texelFetch(uNormal, q, 0).xyz;
    return uNormalDecode.x == 1.0 ? n : normalize(n * uNormalDecode.x + uNormalDecode.y);
}
layout(binding = 2) uniform sampler2D uAlbedo;
layout(rgba32f, binding = 0) writeonly uniform image2D uOutput;
layout(std430, binding = 0) readonly buffer Lights { PackedLight lights[]; };
layout(std430, binding = 1) readonly buffer GlobalIndex { uint globalIndex[]; };
layout(std430, binding = 2) readonly buffer PixelClusters { uint pixelCluster[]; };
layout(std430, binding = 3) readonly buffer ActiveIndex { uint activeIndex[]; };
layout(std430, binding = 4) readonly buffer Counts { uint counts[]; };
layout(std430, binding = 5) readonly buffer Offsets { uint offsets[]; };
layout(std430, binding = 6) readonly buffer Lists { uint lists[]; };
layout(std430, binding = 7) writeonly buffer Lighting { uint lighting[]; };

uniform ivec2 uSize;
uniform uint uLightCount;   // every light (brute force)
uniform uint uGlobalCount;  // directional lights, shaded everywhere
uniform bool uBrute;
uniform bool uCounting;
uniform vec3 uAmbient;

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

bool reaches(PackedLight L, vec3 p) {
    if (L.t1.w == kTypeDirectional) return true;
    vec3 v = p - L.t0.xyz;
    float d = length(v);
    if (!(d < L.t0.w) || d <= 0.0) return false;
    if (L.t1.w == kTypeSpot) return dot(v / d, L.t1.xyz) > L.t2.w;
    if (L.t1.w != kTypePoint) return dot(v, L.t1.xyz) > 0.0;
    return true;
}

shared uint sSamples, sEvaluated, sExact;

void main() {
    if (uCounting && gl_LocalInvocationIndex == 0u) {
        sSamples = 0u;
        sEvaluated = 0u;
        sExact = 0u;
    }
    barrier();
    ivec2 px = ivec2(gl_GlobalInvocationID.xy);
    bool inside = px.x < uSize.x && px.y < uSize.y;
    vec4 pd = inside ? texelFetch(uPositionDepth, px, 0) : vec4(0.0);
    if (pd.w > 0.0) {
        vec3 p = pd.xyz;
        vec3 n = storedNormal(px);
        uint first = 0u, count = uLightCount;
        if (!uBrute) {
            uint a = activeIndex[pixelCluster[px.y * uSize.x + px.x]];
            first = offsets[a];
            count = counts[a];
        }
        vec3 e = vec3(0.0);
        uint exact = 0u;
        for (uint k = 0u; k < uGlobalCount + count; ++k) {
            uint index = k < uGlobalCount ? globalIndex[k] : (uBrute ? k - uGlobalCount : lists[first + k - uGlobalCount]);
            if (uBrute && k >= uGlobalCount && lights[index].t1.w == kTypeDirectional) continue;
            PackedLight L = lights[index];
            if (uCounting) {
                if (reaches(L, p)) ++exact;
            } else {
                e += irradiance(L, p, n);
            }
        }
        if (uCounting) {
            atomicAdd(sSamples, 1u);
            atomicAdd(sEvaluated, uGlobalCount + count - (uBrute ? uGlobalCount : 0u));
            atomicAdd(sExact, exact);
        } else {
            imageStore(uOutput, px, vec4(texelFetch(uAlbedo, px, 0).rgb * (e / kPi + uAmbient), 1.0));
        }
    } else if (inside && !uCounting) {
        imageStore(uOutput, px, vec4(0.0));
    }
    barrier();
    if (uCounting && gl_LocalInvocationIndex == 0u) {
        uint group = gl_WorkGroupID.y * gl_NumWorkGroups.x + gl_WorkGroupID.x;
        lighting[3u * group] = sSamples;
        lighting[3u * group + 1u] = sEvaluated;
        lighting[3u * group + 2u] = sExact;
    }
}
