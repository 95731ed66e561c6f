#version 450 core
// G-buffer: world position + view depth (the depth pre-pass Paper IV's keys are computed from; 0 marks
// "no sample" after the clear), the two-sided normal (flipped towards the camera, as the ES client and
// the server's light transport do), and the diffuse albedo.
layout(early_fragment_tests) in;

uniform vec3 uCameraPosition;
uniform mat4 uViewFromWorld;
uniform vec2 uNormalEncode;  // stored normal = n * x + y: (1, 0), or (0.5, 0.5) into a UNORM target

in vec3 vWorldPosition;
in vec3 vNormal;
in vec3 vAlbedo;

layout(location = 0) out vec4 outPositionDepth;
layout(location = 1) out vec4 outNormal;
layout(location = 2) out vec4 outAlbedo;

void main() {
    vec3 n = normalize(vNormal);
    if (dot(n, uCameraPosition - vWorldPosition) < 0.0) n = -n;
    float depth = -(uViewFromWorld * vec4(vWorldPosition, 1.0)).z;
    outPositionDepth = vec4(vWorldPosition, max(depth, 1e-30));
    outNormal = vec4(n * uNormalEncode.x + uNormalEncode.y, 0.0);
    outAlbedo = vec4(vAlbedo, 1.0);
}
