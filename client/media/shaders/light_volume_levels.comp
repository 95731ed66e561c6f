// #version, PATCH_CELLS and light_volume_grid.glsl are prepended.
// One workgroup per light-volume patch (PATCH_CELLS^2 grid cells): the patch's tessellation level is
// PATCH_CELLS / s for the largest block size s (a power of two) at which every s x s block of its grid
// is flat, so that the block's two triangles stand in for its 2 s^2 fine ones. A block is flat when the
// surface points its (s + 1)^2 grid vertices read (lightVolumeTexelPoint: where the shadow map saw the
// surface) lie within uTolerance * (distance from the light) of the plane through its corners' points,
// or when none of them is occluded and the block is at most uFarFlatCells wide (they then lie on the
// far sphere, and volumetric_renderer.cpp picks uFarFlatCells so that a flat block's sag stays inside
// kLightVolumeFarSlack, above the range where the airlight ends).
// s = 1 (level PATCH_CELLS) is the fixed grid itself and always allowed.
// Level 0 culls the patch (light_volume.tesc discards it): with uCull, when all its grid vertices lie
// outside one side plane of the camera's view pyramid (x = +-w, y = +-w in uCullClipFromWorld, planes
// through the eye, so no near or far plane: the pass clamps depth instead). Every tessellated vertex is
// one of those grid vertices, so the patch's triangles lie in their hull, where no view ray of the
// image reaches, and a shared edge's gap can only open there too. With uKeepEyeRay, patches the eye's
// count may need are kept whatever the view (eyeRayMayCross, light_volume_grid.glsl).
layout(local_size_x = 256) in;
layout(std430, binding = 0) writeonly buffer Levels { uint levels[]; };
uniform int uPatches;
uniform float uTolerance;
uniform int uFarFlatCells;
uniform bool uCull;
uniform mat4 uCullClipFromWorld;
uniform bool uKeepEyeRay;

#define SIDE (PATCH_CELLS + 1)
shared vec4 sVertex[SIDE * SIDE];  // xyz surface point, w = 1 where unoccluded
shared uint sRejected;             // bit k: some 2^k x 2^k block is not flat
shared uint sOutside;              // bit j: every grid vertex is outside side plane j

vec4 vertexAt(ivec2 local) { return sVertex[local.y * SIDE + local.x]; }

// Whether surface point q lies flat in the s x s block whose lower corner is `b`.
bool flatIn(ivec2 b, int s, vec4 q) {
    vec4 c00 = vertexAt(b), c10 = vertexAt(b + ivec2(s, 0)), c01 = vertexAt(b + ivec2(0, s)), c11 = vertexAt(b + ivec2(s, s));
    float unoccluded = c00.w + c10.w + c01.w + c11.w + q.w;
    if (unoccluded == 5.0) return s <= uFarFlatCells;
    if (unoccluded != 0.0) return false;  // an occluder's silhouette: distances jump
    vec3 n = cross(c11.xyz - c00.xyz, c01.xyz - c10.xyz);
    float len = length(n);
    if (!(len > 0.0)) return false;
    vec3 centre = 0.25 * (c00.xyz + c10.xyz + c01.xyz + c11.xyz);
    return abs(dot(q.xyz - centre, n)) <= uTolerance * distance(q.xyz, uLightPosition) * len;
}

void main() {
    ivec2 patchId = ivec2(gl_WorkGroupID.xy);
    uint t = gl_LocalInvocationIndex;
    if (t == 0u) {
        sRejected = 0u;
        sOutside = 15u;
    }
    barrier();
    uint outside = 15u;
    for (uint q = t; q < uint(SIDE * SIDE); q += 256u) {
        ivec2 local = ivec2(int(q) % SIDE, int(q) / SIDE);
        bool unoccluded;
        vec3 w = lightVolumeTexelPoint(patchId * PATCH_CELLS + local, unoccluded);
        sVertex[q] = vec4(w, unoccluded ? 1.0 : 0.0);
        if (uCull) {
            bool unused;
            vec4 c = uCullClipFromWorld * vec4(lightVolumeGridVertex(patchId * PATCH_CELLS + local, unused), 1.0);
            outside &= (c.x < -c.w ? 1u : 0u) | (c.x > c.w ? 2u : 0u) | (c.y < -c.w ? 4u : 0u) | (c.y > c.w ? 8u : 0u);
        }
    }
    if (uCull) atomicAnd(sOutside, outside);
    barrier();
    uint rejected = 0u;
    for (uint q = t; q < uint(SIDE * SIDE); q += 256u) {
        ivec2 local = ivec2(int(q) % SIDE, int(q) / SIDE);
        vec4 v = sVertex[q];
        for (int k = 1, s = 2; s <= PATCH_CELLS; ++k, s *= 2) {
            // every block that holds this vertex: up to two along each axis where it sits on a border
            ivec2 hi = min(local / s, ivec2(PATCH_CELLS / s - 1));
            ivec2 lo = min(max(local - 1, ivec2(0)) / s, hi);
            bool ok = true;
            for (int by = lo.y; by <= hi.y; ++by)
                for (int bx = lo.x; bx <= hi.x; ++bx) ok = ok && flatIn(ivec2(bx, by) * s, s, v);
            if (!ok) rejected |= 1u << uint(k);
        }
    }
    atomicOr(sRejected, rejected);
    barrier();
    if (t == 0u) {
        if (uCull && sOutside != 0u && !(uKeepEyeRay && eyeRayMayCross(patchId))) {
            levels[patchId.y * uPatches + patchId.x] = 0u;
            return;
        }
        int s = PATCH_CELLS;
        while (s > 1 && (sRejected & (1u << uint(findLSB(uint(s))))) != 0u) s /= 2;
        levels[patchId.y * uPatches + patchId.x] = uint(PATCH_CELLS / s);
    }
}
