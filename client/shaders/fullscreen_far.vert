#version 300 es
// One triangle covering the viewport at window depth 1 (the far plane), for passes that must touch
// only the pixels no surface was drawn to: with GL_LEQUAL they pass where the depth buffer still
// holds its clear value 1.
precision highp float;
void main() {
    vec2 p = vec2(float((gl_VertexID << 1) & 2), float(gl_VertexID & 2));
    gl_Position = vec4(p * 2.0 - 1.0, 1.0, 1.0);
}
