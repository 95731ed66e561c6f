#version 450 core
// Euclidean distance from uOrigin (camera or light): both volumetric passes need distances along rays,
// not window depth, and R32F keeps them exact.
in vec3 vWorld;
uniform vec3 uOrigin;
layout(location = 0) out float oDistance;
void main() { oDistance = length(vWorld - uOrigin); }
