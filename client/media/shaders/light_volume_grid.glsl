// The vertices of Paper II's light volume (thesis §3.1), shared by the stages that place them: the N x N
// grid over the square [-1, 1]^2, mapped onto the unit disk (Shirley-Chiu concentric map, so the square's
// border lands on the cone's rim) and from there onto directions inside the spot's cone; each vertex is
// pushed out along its direction to the shadow-map distance (or to uFarDistance where nothing occludes).
// Version-less: prepended after the #version line to light_volume.vert, light_volume.tesc,
// light_volume.tese, light_volume_levels.comp and light_volume_mesh.comp (volumetric_renderer.cpp), so
// the fixed grid and the dynamically tessellated one place every grid vertex with the same arithmetic,
// bit for bit.
uniform sampler2D uShadowDistance;  // R32F radial distance, NEAREST
uniform int uGridSize;              // N
uniform vec3 uLightPosition;
uniform vec3 uLightAxis;
uniform vec3 uLightU;
uniform vec3 uLightV;
uniform float uTanOuter;
uniform float uFarDistance;
uniform float uShadowBias;  // relative; keeps the boundary just behind lit surfaces (depth clamp does the rest)

const float kQuarterPi = 0.78539816339744831;

vec2 concentricDisk(vec2 s) {
    if (s.x == 0.0 && s.y == 0.0) return vec2(0.0);
    float r, phi;
    if (abs(s.x) > abs(s.y)) {
        r = s.x;
        phi = kQuarterPi * (s.y / s.x);
    } else {
        r = s.y;
        phi = 2.0 * kQuarterPi - kQuarterPi * (s.x / s.y);
    }
    return r * vec2(cos(phi), sin(phi));
}

vec3 lightDirection(vec2 disk) { return normalize(uLightAxis + uTanOuter * (disk.x * uLightU + disk.y * uLightV)); }

// The disk point of grid vertex ij (0 <= ij < N) and the shadow-map texel it reads.
vec2 gridDisk(ivec2 ij) { return concentricDisk(vec2(ij) / float(uGridSize - 1) * 2.0 - 1.0); }
ivec2 gridTexel(vec2 disk) {
    // The shadow map's projection makes its NDC equal the disk point (see volumetric_renderer.cpp).
    ivec2 size = textureSize(uShadowDistance, 0);
    return clamp(ivec2((disk * 0.5 + 0.5) * vec2(size)), ivec2(0), size - 1);
}

// World position of grid vertex ij; `unoccluded` when no surface holds it back, so it sits on the
// sphere of radius uFarDistance.
vec3 lightVolumeGridVertex(ivec2 ij, out bool unoccluded) {
    vec2 disk = gridDisk(ij);
    float dist = texelFetch(uShadowDistance, gridTexel(disk), 0).r * (1.0 + uShadowBias);
    unoccluded = dist >= uFarDistance;
    return uLightPosition + lightDirection(disk) * min(dist, uFarDistance);
}

// Where the surface that grid vertex ij reads its distance from was rasterised: the centre of that
// texel, at the texel's distance. The vertex itself sits at that distance along its own direction, off
// the surface by the distance's change across part of a texel; these points lie exactly on a flat
// surface, so light_volume_levels.comp judges flatness on them.
vec3 lightVolumeTexelPoint(ivec2 ij, out bool unoccluded) {
    ivec2 texel = gridTexel(gridDisk(ij));
    vec2 centre = (vec2(texel) + 0.5) / vec2(textureSize(uShadowDistance, 0)) * 2.0 - 1.0;
    float dist = texelFetch(uShadowDistance, texel, 0).r;
    unoccluded = dist * (1.0 + uShadowBias) >= uFarDistance;
    return uLightPosition + lightDirection(centre) * min(dist, uFarDistance);
}

// Whether the eye's count (light_volume_eye.frag, VolumetricSettings::countInFrontOfSurface) may cross
// the grid patch `patchId` (PATCH_CELLS^2 cells): it counts along the ray from the eye straight away
// from the light, which meets the boundary in the light's direction uEyeDirection, so a patch whose
// directions lie near it (within 1.5 times the patch's own angular radius around its centre) may. The
// fan never: its triangles hold the light, so a ray from the light runs in their plane, not across.
uniform vec3 uEyeDirection;  // unit, from the light through the eye
bool eyeRayMayCross(ivec2 patchId) {
    ivec2 lo = patchId * PATCH_CELLS;
    vec3 centre = lightDirection(gridDisk(lo + PATCH_CELLS / 2));
    float radius = 0.0;
    for (int c = 0; c < 4; ++c) {
        vec3 corner = lightDirection(gridDisk(lo + ivec2(c & 1, c >> 1) * PATCH_CELLS));
        radius = max(radius, acos(clamp(dot(centre, corner), -1.0, 1.0)));
    }
    return acos(clamp(dot(centre, uEyeDirection), -1.0, 1.0)) <= 1.5 * radius + 1e-4;
}
