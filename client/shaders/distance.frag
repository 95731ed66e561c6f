#version 300 es
// Euclidean distance from uOrigin (camera or light), written as window depth divided by
// uMaxDistance: a DEPTH_COMPONENT32F texture is core ES 3.0 as an attachment and as a sampler, so the
// distances need no colour-buffer extension and keep float precision (the GL 4.5 passes write an R32F
// colour target instead). The depth test on this value keeps the nearest surface along each ray, the
// same one the window depth would keep. Depth 1 (the clear value) reads as "no surface".
precision highp float;
in vec3 vWorld;
uniform vec3 uOrigin;
uniform float uInvMaxDistance;
void main() { gl_FragDepth = min(length(vWorld - uOrigin) * uInvMaxDistance, 1.0); }
