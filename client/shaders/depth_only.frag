#version 300 es
// Depth-only pass before the clustered and tiled forward pass: with every sample's nearest depth in
// place first, the forward pass's depth test (GL_EQUAL) shades each pixel once instead of once per
// fragment that is nearest so far in draw order. No colour output: the pass writes depth alone.
precision mediump float;

void main() {}
