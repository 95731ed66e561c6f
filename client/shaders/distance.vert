#version 300 es
// Opaque geometry for the ES 3.0 light volumes' distance passes (client/gl/es3_light_volumes.h): the
// camera's scene distance (where each view ray ends) and each volumetric spot light's radial shadow map.
// Positions only: attribute 0 of client/gl/scene_mesh.h, the others are left unread.
precision highp float;
layout(location = 0) in vec3 aPosition;
uniform mat4 uClipFromWorld;
out vec3 vWorld;
void main() {
    vWorld = aPosition;
    gl_Position = uClipFromWorld * vec4(aPosition, 1.0);
}
