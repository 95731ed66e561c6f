#version 300 es
// The composite L = L_d exp(-beta t) + L_a (client/gl/es3_light_volumes.h) where a view ray meets no
// surface: L_d = 0 there, so the pixel is the airlight alone. clustered.frag composes every surface
// pixel itself (before its tone map); this covers the rest, after it, drawn at the far plane with
// GL_LEQUAL (fullscreen_far.vert).
precision highp float;
precision highp sampler2D;
uniform sampler2D uAirlight;
uniform float uExposure;
uniform bool uDisplayOutput;  // true: the target is 8-bit, so tone-map here
layout(location = 0) out vec4 fragColor;

// clustered.frag's toneMap (shared/image.h toneMap on the CPU), line for line.
vec3 toneMap(vec3 c) {
    c = max(c * uExposure, vec3(0.0));
    float peak = max(c.r, max(c.g, c.b));
    if (peak > 0.0) c *= (peak / (1.0 + peak)) / peak;
    vec3 lo = 12.92 * c;
    vec3 hi = 1.055 * pow(c, vec3(1.0 / 2.4)) - 0.055;
    return mix(hi, lo, vec3(lessThanEqual(c, vec3(0.0031308))));
}

void main() {
    vec3 airlight = texelFetch(uAirlight, ivec2(gl_FragCoord.xy), 0).rgb;
    fragColor = vec4(uDisplayOutput ? toneMap(airlight) : airlight, 1.0);
}
