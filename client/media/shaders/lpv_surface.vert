// #version is prepended. Scene geometry with what the surface bounce needs (thesis §3.2, Paper III):
// world position, normal and diffuse albedo, for the reflective shadow map (lpv_rsm.frag) and for the
// LPV's indirect light on surfaces (lpv_surface.frag).
layout(location = 0) in vec3 aPosition;
layout(location = 1) in vec3 aNormal;
layout(location = 2) in vec3 aAlbedo;
uniform mat4 uClipFromWorld;
out vec3 vWorld;
out vec3 vNormal;
out vec3 vAlbedo;
void main() {
    vWorld = aPosition;
    vNormal = aNormal;
    vAlbedo = aAlbedo;
    gl_Position = uClipFromWorld * vec4(aPosition, 1.0);
}
