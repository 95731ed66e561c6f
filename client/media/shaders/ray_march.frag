// #version and airlight.glsl are prepended.
// Baseline (thesis §3.1, Dobashi et al. 2002 style): shadow-map ray marching of the same airlight
// integrand, uSteps midpoint samples over the part of the view ray that can be lit at all (inside the
// spot's cone and range sphere, before the scene surface), one shadow-map lookup per sample. Clipping
// to the cone first makes this a fair baseline: no samples are wasted outside the light.
// Unlike the light volume's closed form it evaluates the medium's Henyey-Greenstein phase at every
// sample (shared/medium.h's convention: cosTheta between the light's travel direction and -dir), so it
// is the GPU method that stays consistent for g != 0.
uniform vec3 uEye;
uniform mat4 uWorldFromClip;
uniform vec2 uViewportSize;
uniform sampler2D uSceneDistance;
uniform sampler2D uShadowDistance;
uniform mat4 uShadowClipFromWorld;
uniform vec3 uLightAxis;
uniform float uCosOuter;
uniform float uShadowBias;
uniform int uSteps;
uniform float uPhaseG;  // Henyey-Greenstein g, |g| < 1; 0 = isotropic
layout(location = 0) out vec4 oColor;

bool inCone(vec3 x) {
    vec3 v = x - uLightPosition;
    return dot(v, uLightAxis) >= uCosOuter * length(v);
}

// The ray's interval inside the forward nappe of the cone, within [a, b]: a convex set (half-angle
// <= 90 degrees), so the hull of the pieces between the quadric's roots that test inside is exact.
vec2 clipToCone(vec3 eye, vec3 dir, float a, float b) {
    vec3 m = eye - uLightPosition;
    float c2 = uCosOuter * uCosOuter;
    float dw = dot(uLightAxis, dir), dm = dot(uLightAxis, m);
    float qa = dw * dw - c2, qb = 2.0 * (dw * dm - c2 * dot(dir, m)), qc = dm * dm - c2 * dot(m, m);
    float r1 = a, r2 = a;
    float disc = qb * qb - 4.0 * qa * qc;
    if (abs(qa) > 1e-7 && disc >= 0.0) {
        float q = -0.5 * (qb + (qb >= 0.0 ? 1.0 : -1.0) * sqrt(disc));
        r1 = q / qa;
        r2 = q != 0.0 ? qc / q : r1;
        if (r1 > r2) { float s = r1; r1 = r2; r2 = s; }
    } else if (abs(qa) <= 1e-7 && abs(qb) > 1e-12) {
        r1 = r2 = -qc / qb;
    }
    r1 = clamp(r1, a, b);
    r2 = clamp(r2, a, b);
    float lo = b, hi = a;
    if (r1 > a && inCone(eye + dir * (0.5 * (a + r1)))) { lo = min(lo, a); hi = max(hi, r1); }
    if (r2 > r1 && inCone(eye + dir * (0.5 * (r1 + r2)))) { lo = min(lo, r1); hi = max(hi, r2); }
    if (b > r2 && inCone(eye + dir * (0.5 * (r2 + b)))) { lo = min(lo, r2); hi = max(hi, b); }
    return vec2(lo, hi);
}

// 4 pi p_HG(cosTheta): the phase relative to the isotropic 1 / (4 pi) that uLightCoefficient already
// holds, exactly 1 at g = 0 so that isotropic media march the same numbers as before.
float phaseRelativeToIsotropic(float cosTheta) {
    if (uPhaseG == 0.0) return 1.0;
    float denom = 1.0 + uPhaseG * uPhaseG - 2.0 * uPhaseG * cosTheta;
    return (1.0 - uPhaseG * uPhaseG) / (denom * sqrt(denom));
}

void main() {
    vec2 ndc = gl_FragCoord.xy / uViewportSize * 2.0 - 1.0;
    vec4 far = uWorldFromClip * vec4(ndc, 1.0, 1.0);
    vec3 dir = normalize(far.xyz / far.w - uEye);
    float tScene = texelFetch(uSceneDistance, ivec2(gl_FragCoord.xy), 0).r;
    vec3 toLight = uLightPosition - uEye;
    float tc = dot(toLight, dir);
    float hTrue = length(cross(toLight, dir));
    oColor = vec4(0.0);
    if (hTrue >= uLightRange) return;
    float halfChord = sqrt((uLightRange - hTrue) * (uLightRange + hTrue));
    vec2 span = clipToCone(uEye, dir, max(0.0, tc - halfChord), min(tScene, tc + halfChord));
    if (!(span.y > span.x)) return;
    float dt = (span.y - span.x) / float(uSteps);
    ivec2 size = textureSize(uShadowDistance, 0);
    vec3 sum = vec3(0.0);
    float h2 = kAirlightMinDistance * kAirlightMinDistance;
    for (int k = 0; k < uSteps; ++k) {
        float t = span.x + (float(k) + 0.5) * dt;
        vec3 x = uEye + t * dir;
        vec3 lx = x - uLightPosition;
        float d2 = dot(lx, lx);
        float d = sqrt(d2);
        vec4 sc = uShadowClipFromWorld * vec4(x, 1.0);
        ivec2 texel = clamp(ivec2((sc.xy / sc.w * 0.5 + 0.5) * vec2(size)), ivec2(0), size - 1);
        if (d > texelFetch(uShadowDistance, texel, 0).r * (1.0 + uShadowBias)) continue;
        float cosTheta = clamp(-dot(lx, dir) / max(d, kAirlightMinDistance), -1.0, 1.0);
        sum += exp(-uBeta * (t + d)) / max(d2, h2) * phaseRelativeToIsotropic(cosTheta);
    }
    oColor = vec4(uLightCoefficient * sum * dt, 0.0);
}
