// #version is prepended. Reflective shadow map (Dachsbacher and Stamminger 2005; thesis §3.2, Paper III:
// the LPV's surface-bounce seed): per texel the first surface the spot light sees, its world position
// (w = 1 where lit), its normal turned towards the light, and the flux it reflects diffusely,
// albedo * I * omega * exp(-beta d): the light's intensity over the texel's solid angle
// omega = (2 tan(half angle) / N)^2 cos^3(theta) of the square shadow-map frustum, attenuated by the
// medium on the way, with the same hard cone and range as the single-scattering passes.
in vec3 vWorld;
in vec3 vNormal;
in vec3 vAlbedo;
uniform vec3 uLightPosition;
uniform vec3 uLightAxis;
uniform vec3 uIntensity;
uniform vec3 uBeta;
uniform float uCosOuter;
uniform float uLightRange;
uniform float uTexelSolidAngle;  // (2 tan(half angle) / N)^2: a texel's solid angle on the axis
layout(location = 0) out vec4 oPosition;
layout(location = 1) out vec4 oNormal;
layout(location = 2) out vec4 oFlux;
void main() {
    vec3 l = vWorld - uLightPosition;
    float d = length(l);
    float c = dot(l, uLightAxis) / max(d, 1e-30);
    bool lit = d < uLightRange && c >= uCosOuter;
    vec3 n = normalize(vNormal);
    n = dot(n, l) > 0.0 ? -n : n;  // single-sided walls reflect on the side the light sees
    oPosition = vec4(vWorld, lit ? 1.0 : 0.0);
    oNormal = vec4(n, 0.0);
    oFlux = vec4(lit ? vAlbedo * uIntensity * (uTexelSolidAngle * c * c * c) * exp(-uBeta * d) : vec3(0.0), 0.0);
}
