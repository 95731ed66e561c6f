#version 450 core
// 5D cone support (Paper IV §4.1's explicit normal cones, used for light culling as in Olsson et al.
// 2012): per active cluster, the smallest dot(axis, p) over its samples p (view space), with the axis
// of the cluster's explicit cone from the Bounds pass. Every sample then lies on the far side of the
// plane dot(axis, x) = support, which is what lets light_assign.comp cull a light behind the cluster's
// surfaces with the samples' own extent along the axis, not the (tilted) box's. Float min via
// order-preserving bits and atomicMin, as light_bvh.comp's scene box, into the unused w of the
// cluster box's min corner (word 8 i + 3 of the Bounds buffer; cluster_bounds.comp starts it at +max).
layout(local_size_x = 8, local_size_y = 8) in;

layout(binding = 0) uniform sampler2D uPositionDepth;
layout(std430, binding = 0) readonly buffer PixelClusters { uint pixelCluster[]; };
layout(std430, binding = 1) readonly buffer ActiveIndex { uint activeIndex[]; };
layout(std430, binding = 2) readonly buffer Cones { vec4 cones[]; };
layout(std430, binding = 3) buffer BoundsWords { uint boxWords[]; };

uniform ivec2 uSize;
uniform mat4 uViewFromWorld;

uint orderedBits(float f) {
    uint u = floatBitsToUint(f);
    return (u & 0x80000000u) != 0u ? ~u : u | 0x80000000u;
}

void main() {
    ivec2 p = ivec2(gl_GlobalInvocationID.xy);
    if (p.x >= uSize.x || p.y >= uSize.y) return;
    vec4 pd = texelFetch(uPositionDepth, p, 0);
    if (pd.w <= 0.0) return;
    uint a = activeIndex[pixelCluster[p.y * uSize.x + p.x]];
    vec3 v = (uViewFromWorld * vec4(pd.xyz, 1.0)).xyz;
    atomicMin(boxWords[8u * a + 3u], orderedBits(dot(cones[a].xyz, v)));
}
