#version 450 core
// Optional depth-only pass before the G-buffer (GpuClusterConfig::depthPrepass): with each pixel's nearest
// depth in place, the G-buffer pass (depth test EQUAL) writes its colour targets once per pixel instead of
// once per fragment nearest so far in draw order. gbuffer.vert's invariant gl_Position makes the depths match.
void main() {}
