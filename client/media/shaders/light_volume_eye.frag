// #version is prepended.
// Whether the eye lies in the lit volume, for the count of the boundaries in front of the visible
// surface (VolumetricSettings::countInFrontOfSurface): drawn into one R32F pixel, additively, by a
// camera at the eye looking straight away from the light, so that the pixel's ray is the one from the
// eye outwards along the light's radial direction. The volume is star-shaped around the light (every
// radial ray leaves it once), so that ray crosses the boundary once where the eye is inside and never
// where it is outside; with the faces wound outward, a back face (+1) is where it leaves and a front
// face (-1) where it would enter. The sum is 1 inside and 0 outside, counted by the same rasteriser
// and the same vertices as the boundaries themselves.
layout(location = 0) out float oCount;
void main() { oCount = gl_FrontFacing ? -1.0 : 1.0; }
