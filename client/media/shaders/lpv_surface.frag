// #version is prepended. Indirect light on surfaces from the LPV (thesis §3.2, Paper III; Kaplanyan and
// Dachsbacher 2010): the accumulated volume's radiance, L = h * SH (lpv.h), looked up half a cell in
// front of the surface (the cell behind a wall holds the other side's light) and turned into the
// irradiance E = int L(w) max(0, -w.n) dw = h (0.886227 L00 - 1.023327 L1 . n) (SH band weights pi and
// 2 pi / 3 of the clamped cosine; w is the direction light travels), clamped at 0 and damped against
// self-illumination (below); the diffuse radiance
// albedo / pi * E, attenuated by exp(-beta t) to the eye. Only the surface the camera sees: fragments
// farther than the scene distance are dropped (the target has no depth buffer of its own).
in vec3 vWorld;
in vec3 vNormal;
in vec3 vAlbedo;
uniform vec3 uEye;
uniform sampler2D uSceneDistance;
uniform sampler3D uAccum;
uniform ivec3 uDims;
uniform vec3 uOrigin;
uniform float uCellSize;
uniform vec3 uBeta;
layout(location = 0) out vec4 oColor;

vec4 sh(vec3 cellCoord, int channel) {
    vec3 c = clamp(cellCoord, vec3(0.5), vec3(uDims) - 0.5);
    c.z += float(channel * uDims.z);
    return texture(uAccum, c / vec3(uDims.xy, 3 * uDims.z));
}

void main() {
    vec3 toEye = uEye - vWorld;
    float t = length(toEye);
    float tScene = texelFetch(uSceneDistance, ivec2(gl_FragCoord.xy), 0).r;
    if (t > tScene * 1.001 + 1e-4) discard;
    vec3 n = normalize(vNormal);
    n = dot(n, toEye) < 0.0 ? -n : n;  // the side the camera sees
    vec3 cellCoord = (vWorld + 0.5 * uCellSize * n - uOrigin) / uCellSize;
    vec3 e;
    for (int c = 0; c < 3; ++c) {
        vec4 s = sh(cellCoord, c);
        float next = sh(cellCoord + n, c).x;
        // Self-illumination: 2-band SH cannot hold "only upwards", so the surface's own bounce, once the
        // propagation has spread it into sideways lobes, would light the surface again. Light that
        // comes from the surface itself falls off along its normal; where band 0 one cell further out
        // is lower, the lookup is damped by that ratio (the directional-derivative damping of
        // Kaplanyan's CryEngine 3 LPV, 2009). Light arriving from elsewhere does not fall off
        // towards the surface and is kept.
        float damp = s.x > 0.0 ? clamp(next / s.x, 0.0, 1.0) : 0.0;
        e[c] = damp * max(0.0, 0.886227 * s.x - 1.023327 * dot(s.yzw, n));
    }
    oColor = vec4(vAlbedo * (0.31830989 * uCellSize) * e * exp(-uBeta * t), 0.0);
}
