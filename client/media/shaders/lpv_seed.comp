// #version is prepended. Seeds the LPV with single scattering (thesis §3.2, Paper III: "light scattered
// once"): the power a spot light's lit, unshadowed medium scatters per unit volume in each cell,
// sigma_s I exp(-beta d) / d^2, averaged over uSamples^3 stratified points of the cell, with the same
// light model and shadow-map test as the single-scattering passes (hard cone, 1/d^2 cut at the range,
// d clamped). It is injected isotropically (band 0 only: isotropic phase) into the state and into the
// accumulated volume.
layout(local_size_x = 4, local_size_y = 4, local_size_z = 4) in;
layout(rgba32f, binding = 0) uniform image3D uState;
layout(rgba32f, binding = 2) uniform image3D uAccum;
uniform ivec3 uDims;
uniform vec3 uOrigin;
uniform float uCellSize;
uniform int uSamples;
uniform vec3 uLightPosition;
uniform vec3 uLightAxis;
uniform vec3 uPowerCoefficient;  // sigma_s * I
uniform vec3 uBeta;
uniform float uCosOuter;
uniform float uLightRange;
uniform float uMinDistance;
uniform float uShadowBias;
uniform sampler2D uShadowDistance;
uniform mat4 uShadowClipFromWorld;

void main() {
    ivec3 cell = ivec3(gl_GlobalInvocationID);
    if (any(greaterThanEqual(cell, uDims))) return;
    ivec2 size = textureSize(uShadowDistance, 0);
    vec3 sum = vec3(0.0);
    int n = max(uSamples, 1);
    for (int k = 0; k < n * n * n; ++k) {
        vec3 sub = (vec3(k % n, (k / n) % n, k / (n * n)) + 0.5) / float(n);
        vec3 x = uOrigin + (vec3(cell) + sub) * uCellSize;
        vec3 lx = x - uLightPosition;
        float d = length(lx);
        if (d >= uLightRange || dot(lx, uLightAxis) < uCosOuter * d) continue;
        vec4 sc = uShadowClipFromWorld * vec4(x, 1.0);
        ivec2 texel = clamp(ivec2((sc.xy / sc.w * 0.5 + 0.5) * vec2(size)), ivec2(0), size - 1);
        if (d > texelFetch(uShadowDistance, texel, 0).r * (1.0 + uShadowBias)) continue;
        float dc = max(d, uMinDistance);
        sum += exp(-uBeta * d) / (dc * dc);
    }
    vec3 power = uPowerCoefficient * sum / float(n * n * n);
    for (int c = 0; c < 3; ++c) {
        ivec3 g = cell + ivec3(0, 0, c * uDims.z);
        vec4 add = vec4(0.28209479 * power[c], 0.0, 0.0, 0.0);
        imageStore(uState, g, imageLoad(uState, g) + add);
        imageStore(uAccum, g, imageLoad(uAccum, g) + add);
    }
}
