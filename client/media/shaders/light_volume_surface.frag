// #version and airlight.glsl are prepended.
// The light volume's boundaries behind the visible surface (thesis §3.1, counted the way z-fail shadow
// volumes count them): every one of them adds s_j * A(eye, t_scene), so together they add
// A(eye, t_scene) times their sign sum, which is 1 where the visible surface lies in lit space and 0
// elsewhere. The volume pass leaves that sum in the stencil buffer without shading them (depth test
// against the scene, +1 for back faces and -1 for front faces that fail it); this full-screen pass,
// stencil-tested for 1, adds the one airlight per pixel that stands in for all of them.
// With countInFrontOfSurface the stencil holds the count of the boundaries in front of the surface
// instead, front faces +1 and back faces -1: the surface's inside minus the eye's, so the pass is
// tested for 1 where light_volume_eye.frag found the eye outside and for 0 where it found it inside
// (light_volume_surface.vert).
uniform vec3 uEye;
uniform mat4 uWorldFromClip;
uniform vec2 uViewportSize;
uniform sampler2D uSceneDistance;
layout(location = 0) out vec4 oColor;
void main() {
    vec2 ndc = gl_FragCoord.xy / uViewportSize * 2.0 - 1.0;
    vec4 far = uWorldFromClip * vec4(ndc, 1.0, 1.0);
    vec3 dir = normalize(far.xyz / far.w - uEye);
    float tScene = texelFetch(uSceneDistance, ivec2(gl_FragCoord.xy), 0).r;
    oColor = vec4(airlightFromEye(uEye, dir, tScene), 0.0);
}
