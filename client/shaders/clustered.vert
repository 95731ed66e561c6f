#version 300 es
// Forward pass of the clustered and tiled paths: like forward.vert, plus the view depth the fragment
// shader picks its cluster with (thesis §4.1: a cluster key from screen position and view depth).
precision highp float;

layout(location = 0) in vec3 aPosition;
layout(location = 1) in vec3 aNormal;
layout(location = 2) in vec3 aAlbedo;

uniform mat4 uClipFromWorld;
uniform mat4 uViewFromWorld;

out vec3 vWorldPosition;
out vec3 vNormal;
out vec3 vAlbedo;
// Linear in view space, so perspective-correct interpolation gives the fragment's exact view depth.
out float vViewDepth;
// The depth-only pass (depth_only.frag) and the forward pass run this shader in two programs: the
// forward pass's GL_EQUAL depth test needs the same gl_Position in both.
invariant gl_Position;

void main() {
    vWorldPosition = aPosition;
    vNormal = aNormal;
    vAlbedo = aAlbedo;
    vViewDepth = -(uViewFromWorld * vec4(aPosition, 1.0)).z;
    gl_Position = uClipFromWorld * vec4(aPosition, 1.0);
}
