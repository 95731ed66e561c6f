// #version is prepended. Multiple scattering in the medium from the LPV (thesis §3.2, Paper III: "ray
// marching in the LPV"): along each view ray up to the scene surface, the light the LPV holds (light
// scattered at least once) scattered once more towards the eye, sigma_s / (4 pi) * fluence, attenuated
// by exp(-beta t). Fluence = h * 2 sqrt(pi) * accumulated band 0 (lpv.h); uGatherScale carries
// sigma_s / (4 pi) * h * 2 sqrt(pi). Midpoint samples over the ray's part inside the volume, trilinear
// lookups kept inside each channel's slab.
uniform vec3 uEye;
uniform mat4 uWorldFromClip;
uniform vec2 uViewportSize;
uniform sampler2D uSceneDistance;
uniform sampler3D uAccum;
uniform ivec3 uDims;
uniform vec3 uOrigin;
uniform float uCellSize;
uniform vec3 uBeta;
uniform vec3 uGatherScale;
uniform int uSteps;
layout(location = 0) out vec4 oColor;

float band0(vec3 cellCoord, int channel) {
    vec3 c = clamp(cellCoord, vec3(0.5), vec3(uDims) - 0.5);
    c.z += float(channel * uDims.z);
    return texture(uAccum, c / vec3(uDims.xy, 3 * uDims.z)).x;
}

void main() {
    vec2 ndc = gl_FragCoord.xy / uViewportSize * 2.0 - 1.0;
    vec4 far = uWorldFromClip * vec4(ndc, 1.0, 1.0);
    vec3 dir = normalize(far.xyz / far.w - uEye);
    float tScene = texelFetch(uSceneDistance, ivec2(gl_FragCoord.xy), 0).r;
    vec3 boxMax = uOrigin + vec3(uDims) * uCellSize;
    vec3 inv = 1.0 / dir;
    vec3 ta = (uOrigin - uEye) * inv, tb = (boxMax - uEye) * inv;
    vec3 tmin = min(ta, tb), tmax = max(ta, tb);
    float t0 = max(0.0, max(tmin.x, max(tmin.y, tmin.z)));
    float t1 = min(tScene, min(tmax.x, min(tmax.y, tmax.z)));
    oColor = vec4(0.0);
    if (!(t1 > t0)) return;
    float dt = (t1 - t0) / float(uSteps);
    vec3 sum = vec3(0.0);
    for (int k = 0; k < uSteps; ++k) {
        float t = t0 + (float(k) + 0.5) * dt;
        vec3 cellCoord = (uEye + t * dir - uOrigin) / uCellSize;
        sum += exp(-uBeta * t) * vec3(band0(cellCoord, 0), band0(cellCoord, 1), band0(cellCoord, 2));
    }
    oColor = vec4(uGatherScale * sum * dt, 0.0);
}
