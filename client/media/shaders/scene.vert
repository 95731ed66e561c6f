#version 450 core
// Opaque geometry for the distance passes: the camera's scene-distance buffer (where each view ray
// ends) and the spot light's shadow map (radial distance from the light).
layout(location = 0) in vec3 aPosition;
uniform mat4 uClipFromWorld;
out vec3 vWorld;
void main() {
    vWorld = aPosition;
    gl_Position = uClipFromWorld * vec4(aPosition, 1.0);
}
