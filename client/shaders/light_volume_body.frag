// Assembled at build time after es3_prelude.glsl and client/media/shaders/airlight.glsl into
// light_volume.frag (client/CMakeLists.txt). Paper II (thesis §3.1), as client/media/shaders/
// light_volume.frag on GL 4.5: every fragment of the light volume is one boundary t_b of a lit
// interval on its view ray and adds s_j * A(eye, min(t_b, t_scene)); outward-wound front faces enter
// lit space (-A), back faces leave it (+A), and the clamp at the scene distance makes the pairs behind
// the first surface cancel. The scene distance is a depth texture (distance.frag).
in vec3 vWorld;
uniform vec3 uEye;
uniform sampler2D uSceneDistance;  // DEPTH_COMPONENT32F: distance / uSceneMaxDistance, 1 = no surface
uniform float uSceneMaxDistance;
layout(location = 0) out vec4 oColor;
void main() {
    vec3 v = vWorld - uEye;
    float t = length(v);
    oColor = vec4(0.0);
    // A branch, not discard: see the GL 4.5 shader (llvmpipe compile time); adding zero is the same.
    if (t > 1e-6) {
        float depth = texelFetch(uSceneDistance, ivec2(gl_FragCoord.xy), 0).r;
        float tScene = depth < 1.0 ? depth * uSceneMaxDistance : 1e30;
        vec3 a = airlightFromEye(uEye, v / t, min(t, tScene));
        oColor = vec4(gl_FrontFacing ? -a : a, 0.0);
    }
}
