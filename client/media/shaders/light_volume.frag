// #version and airlight.glsl are prepended.
// Paper II: every fragment of the light volume is one boundary t_b of a lit interval on its view ray;
// it adds s_j * A(eye, min(t_b, t_scene)). The index buffer winds every face outward, so a front face
// (seen from outside) is where the ray enters lit space: -A; a back face is where it leaves: +A.
// Clamping at the scene distance makes the pairs behind the first surface cancel exactly.
// Early depth and stencil tests: with the hidden-boundary count (light_volume_surface.frag) the
// fragments behind the scene are never shaded (counted in the stencil buffer the z-fail way, or with
// countInFrontOfSurface not touched at all, so that the coarse depth test drops them by the tile).
layout(early_fragment_tests) in;
in vec3 vWorld;
uniform vec3 uEye;
uniform sampler2D uSceneDistance;
layout(location = 0) out vec4 oColor;
void main() {
    vec3 v = vWorld - uEye;
    float t = length(v);
    oColor = vec4(0.0);
    // The boundary passes through the eye: A(eye, eye) = 0, so the fragment adds nothing. A branch, not
    // discard: a discard ahead of airlight.glsl's loops made llvmpipe's LLVM loop passes blow up
    // (minutes per compile), and adding zero is the same result under additive blending.
    if (t > 1e-6) {
        float tScene = texelFetch(uSceneDistance, ivec2(gl_FragCoord.xy), 0).r;
        vec3 a = airlightFromEye(uEye, v / t, min(t, tScene));
        oColor = vec4(gl_FrontFacing ? -a : a, 0.0);
    }
}
