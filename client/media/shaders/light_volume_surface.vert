#version 450 core
// light_volume_surface.frag's triangle covering the viewport. With uEyeCounted (the count of the
// boundaries in front of the surface, VolumetricSettings::countInFrontOfSurface) the pass is drawn
// twice, for the eye outside the lit volume and inside it (uEyeInside), and the draw for the case that
// light_volume_eye.frag did not count collapses to a point here, so it makes no fragments at all.
uniform bool uEyeCounted;
uniform int uEyeInside;
uniform sampler2D uEyeCount;
void main() {
    vec2 p = vec2(float((gl_VertexID << 1) & 2), float(gl_VertexID & 2));
    gl_Position = vec4(p * 2.0 - 1.0, 0.0, 1.0);
    if (uEyeCounted && int(round(texelFetch(uEyeCount, ivec2(0), 0).r)) != uEyeInside) gl_Position = vec4(0.0, 0.0, 0.0, 1.0);
}
