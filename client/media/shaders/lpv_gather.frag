// #version is prepended. Multiple scattering in the medium from the LPV (thesis §3.2, Paper III: "ray
// marching in the LPV"): along each view ray up to the scene surface, the light the LPV holds (light
// scattered at least once) scattered once more towards the eye, sigma_s / (4 pi) * fluence, attenuated
// by exp(-beta t). Fluence = h * 2 sqrt(pi) * accumulated band 0 (lpv.h); uGatherScale carries
// sigma_s / (4 pi) * h * 2 sqrt(pi). Midpoint samples over the ray's part inside the volume.
//
// Lookups do not interpolate across blockers. Plain trilinear filtering blends a sample with the cells
// up to one cell away, whatever lies between: within half a cell of a wall, a view ray in the hall read
// the light on the wall's other side (the fog hall's sun beam outside its west wall, the medium above
// its ceiling). That is the light bleeding of low-resolution LPVs (Kaplanyan and Dachsbacher 2010): in
// the fog hall, the cells outside it gave its image 0.14 (16^3) and 0.05 (32^3) of the path tracer's
// multiple scattering, none of it physical. So each sample has a home cell, the cell the ray is in on the eye's side of the
// blockers (below), and along each axis the lookup moves towards the home cell's centre by the covered
// share of the face between the home cell and the stencil's other cell (the larger of the two
// directions' blockers of lpv.h): in open medium this is trilinear filtering, across a wall the home
// side's value, bilinear in the wall's plane. Still one filtered lookup per channel, a convex
// combination of the cells: it never adds light.
//
// Home cell. A wall inside a cell has its blocker on the nearest face, so the cell that holds a sample
// need not be on the sample's side (a ceiling 0.25 cells above a face: a ray from the hall crosses the
// face and ends 0.25 cells into the cell above, which holds the light above the ceiling). The view ray
// reaches the sample without meeting a surface, so it never crossed the wall: the home cell follows the
// ray from the eye's cell and does not move across a face that is mostly covered. A blocker's surfaces
// lie within half a cell of its face (its dual cell, lpv.cpp), so a sample more than half a cell past
// that face went around them (a pillar beside the ray), and the home cell catches up with it.
uniform vec3 uEye;
uniform mat4 uWorldFromClip;
uniform vec2 uViewportSize;
uniform sampler2D uSceneDistance;
uniform sampler3D uAccum;
// Per cell at texel cell + 1 (lpv.cpp): xyz the covered share of its +x, +y, +z faces, the larger of
// the two directions' blockers; w 1 where a face of the 2 x 2 x 2 stencil from this cell up is covered.
uniform sampler3D uBlockers;
uniform ivec3 uDims;
uniform vec3 uOrigin;
uniform float uCellSize;
uniform vec3 uBeta;
uniform vec3 uGatherScale;
uniform int uSteps;
layout(location = 0) out vec4 oColor;

// Open share of the face between cells c and c + e_k, for light either way.
float openFace(ivec3 c, int k) { return 1.0 - texelFetch(uBlockers, c + 1, 0)[k]; }

// Moves `home` towards the cell holding cell coordinate q, never across a mostly covered face, and
// catches up where q lies more than half a cell past the face it stopped at (see above).
ivec3 follow(ivec3 home, vec3 q) {
    ivec3 target = clamp(ivec3(floor(q)), ivec3(0), uDims - 1);
    for (int k = 0; k < 3; ++k) {
        if (abs(q[k] - (float(home[k]) + 0.5)) > 1.0) {
            home[k] = target[k];
            continue;
        }
        if (target[k] != home[k]) {
            ivec3 next = home;
            next[k] = target[k];
            if (openFace(min(home, next), k) >= 0.5) home = next;
        }
    }
    return home;
}

// Band 0 of the accumulated volume at cell coordinate q, filtered trilinearly by the hardware, with q
// moved towards the home cell's centre along each axis by the covered share of the face that the
// stencil's weights cross from the home cell along that axis: across a wall, the lookup is the home
// side's, bilinear in the wall's plane; where no face of the stencil is covered, it is the plain one.
vec3 lookup(vec3 q, ivec3 home) {
    vec3 p = clamp(q - 0.5, vec3(0.0), vec3(uDims - 1));
    ivec3 i0 = min(ivec3(floor(p)), max(uDims - 2, ivec3(0)));
    if (texelFetch(uBlockers, i0 + 1, 0).w != 0.0) {
        for (int k = 0; k < 3; ++k) {
            float centre = float(home[k]) + 0.5;
            int side = home[k] - i0[k];  // 0 or 1: which of the stencil's two cells along k is home's
            if (side != 0 && side != 1) {
                q[k] = centre;  // home outside the stencil (follow): its own value along k
                continue;
            }
            ivec3 lower = home;
            lower[k] = i0[k];
            q[k] = mix(centre, q[k], openFace(lower, k));
        }
    }
    vec3 c = clamp(q, vec3(0.5), vec3(uDims) - 0.5);
    vec3 size = vec3(uDims.xy, 3 * uDims.z);
    return vec3(texture(uAccum, c / size).x, texture(uAccum, (c + vec3(0, 0, uDims.z)) / size).x,
                texture(uAccum, (c + vec3(0, 0, 2 * uDims.z)) / size).x);
}

void main() {
    vec2 ndc = gl_FragCoord.xy / uViewportSize * 2.0 - 1.0;
    vec4 far = uWorldFromClip * vec4(ndc, 1.0, 1.0);
    vec3 dir = normalize(far.xyz / far.w - uEye);
    float tScene = texelFetch(uSceneDistance, ivec2(gl_FragCoord.xy), 0).r;
    vec3 boxMax = uOrigin + vec3(uDims) * uCellSize;
    vec3 inv = 1.0 / dir;
    vec3 ta = (uOrigin - uEye) * inv, tb = (boxMax - uEye) * inv;
    vec3 tmin = min(ta, tb), tmax = max(ta, tb);
    float t0 = max(0.0, max(tmin.x, max(tmin.y, tmin.z)));
    float t1 = min(tScene, min(tmax.x, min(tmax.y, tmax.z)));
    oColor = vec4(0.0);
    if (!(t1 > t0)) return;
    float dt = (t1 - t0) / float(uSteps);
    vec3 sum = vec3(0.0);
    // The ray starts in the eye's cell (the border cell nearest to it when the eye is outside the grid).
    ivec3 home = clamp(ivec3(floor((uEye + t0 * dir - uOrigin) / uCellSize)), ivec3(0), uDims - 1);
    for (int k = 0; k < uSteps; ++k) {
        float t = t0 + (float(k) + 0.5) * dt;
        vec3 cellCoord = (uEye + t * dir - uOrigin) / uCellSize;
        home = follow(home, cellCoord);
        sum += exp(-uBeta * t) * lookup(cellCoord, home);
    }
    oColor = vec4(uGatherScale * sum * dt, 0.0);
}
