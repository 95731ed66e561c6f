#version 300 es
// Forward shading of every light in the light texture (the brute-force path; clustered shading
// narrows the loop). The light model is shared/light.h's, line for line: windowed 1/d^2 falloff,
// smooth spot cone, cosine-lobe VPLs, diffuse surfaces.
precision highp float;
precision highp int;
precision highp sampler2D;

// Light texture layout (client/gl/light_texture.h): 4 RGBA32F texels per light, kLightsPerRow per row.
//   t0 = position.xyz, range    t1 = direction.xyz, type    t2 = intensity.rgb, cosOuter
//   t3 = cosInner, minDistance, 0, 0
const int kLightsPerRow = 512;
const float kTypePoint = 0.0;
const float kTypeSpot = 1.0;
const float kTypeDirectional = 2.0;
const float kPi = 3.14159265358979;

uniform sampler2D uLights;
uniform int uLightCount;
uniform vec3 uCameraPosition;
uniform vec3 uAmbient;        // fallback term while no server lights are known
uniform float uExposure;
uniform bool uDisplayOutput;  // true: the target is 8-bit, so tone-map here
// Participating medium, as in clustered.frag: L = L_d exp(-beta t) + L_a before tone mapping.
uniform bool uHasMedium;
uniform vec3 uExtinction;  // beta [1/m]
uniform sampler2D uAirlight;

in vec3 vWorldPosition;
in vec3 vNormal;
in vec3 vAlbedo;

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

void main() {
    vec3 n = normalize(vNormal);
    // Surfaces are two-sided, as in the server's light transport.
    if (dot(n, uCameraPosition - vWorldPosition) < 0.0) n = -n;
    vec3 e = vec3(0.0);
    for (int i = 0; i < uLightCount; ++i) e += irradiance(i, vWorldPosition, n);
    vec3 radiance = vAlbedo * (e / kPi + uAmbient);
    if (uHasMedium)
        radiance = radiance * exp(-uExtinction * length(vWorldPosition - uCameraPosition)) +
                   texelFetch(uAirlight, ivec2(gl_FragCoord.xy), 0).rgb;
    fragColor = vec4(uDisplayOutput ? toneMap(radiance) : radiance, 1.0);
}
