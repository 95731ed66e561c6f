#version 450 core
// G-buffer pass of the gl45 deferred path: world position, normal and albedo per vertex.
layout(location = 0) in vec3 aPosition;
layout(location = 1) in vec3 aNormal;
layout(location = 2) in vec3 aAlbedo;

uniform mat4 uClipFromWorld;

// The forward pass redraws with depth test EQUAL: both draws must produce the same depths.
invariant gl_Position;

out vec3 vWorldPosition;
out vec3 vNormal;
out vec3 vAlbedo;

void main() {
    vWorldPosition = aPosition;
    vNormal = aNormal;
    vAlbedo = aAlbedo;
    gl_Position = uClipFromWorld * vec4(aPosition, 1.0);
}
