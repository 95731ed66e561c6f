// #version is prepended. One propagation step of the light propagation volume (thesis §3.2, Paper III;
// Kaplanyan and Dachsbacher 2010), gather form: each cell of each colour channel collects the flux its
// six face neighbours send through the shared faces, then the medium acts on the result.
//
// State per cell and channel: 2-band SH (x = band 0, yzw = band 1 along world x, y, z) of the light
// carried by the cell in one step; 2 sqrt(pi) x is its energy. Channels are stacked along z: channel c
// of cell (i, j, k) is texel (i, j, k + c * uDims.z).
//
// Streaming is a kinetic scheme: the flux through face f is the SH integrated over the sixth of the
// sphere around that face's normal (uFaceA band 0, uFaceB band 1), clamped at 0 and scaled back so the
// six never exceed the cell's energy; it arrives along the face normal with band 0 phi / (2 sqrt(pi))
// and band 1 uArriveBand1 * phi, 1 / (2 uFaceB): the factor that lets a uniform field stream into
// itself, as the transport equation asks (lpv.h; the original LPV's clamped-cosine lobe, 1 / sqrt(3 pi),
// loses 45 % of the net flux per step). So the step is positive and never creates energy. A fraction
// 1 - uStream of each cell stays put: in a stiff cell light scatters many times before it crosses the
// cell, and moving all of it one cell per step would diffuse it as if the mean free path were the cell
// size (see lpv.h for the rate). Fuzzy blockers (uOcclusionPlus/Minus, thesis §3.2) on the face between
// two cells take their share of the flux crossing it in its direction.
//
// The medium acts per step of length h (radiative transfer equation, thesis §3, Arvo 1993): band 0
// times uKeepBand0, band 1 times uKeepBand1. With the exponential integrator these are exp(-sigma_a h)
// and exp(-beta h): absorption removes energy, isotropic scattering removes the direction (band 1) and
// keeps the energy in band 0. The naive explicit step (1 - sigma_a h, 1 - beta h, with the plain linear
// flux and clamped-cosine arrival of the original LPV) is only here as the baseline that tests/media
// shows blowing up once beta h > 2.
layout(local_size_x = 4, local_size_y = 4, local_size_z = 4) in;
layout(rgba32f, binding = 0) uniform readonly image3D uSrc;
layout(rgba32f, binding = 1) uniform writeonly image3D uDst;
layout(rgba32f, binding = 2) uniform image3D uAccum;
// Covered share of the +x, +y, +z faces for light crossing them towards +e_k (uOcclusionPlus) and
// towards -e_k (uOcclusionMinus).
layout(rgba32f, binding = 3) uniform readonly image3D uOcclusionPlus;
layout(rgba32f, binding = 4) uniform readonly image3D uOcclusionMinus;
uniform ivec3 uDims;
uniform vec3 uStream;
uniform vec3 uKeepBand0;
uniform vec3 uKeepBand1;
uniform float uFaceA;
uniform float uFaceB;
uniform float uArriveBand1;
uniform int uPositive;  // 0: the naive baseline's linear flux, neither clamped nor scaled

const ivec3 kFaces[6] = ivec3[6](ivec3(1, 0, 0), ivec3(-1, 0, 0), ivec3(0, 1, 0), ivec3(0, -1, 0), ivec3(0, 0, 1), ivec3(0, 0, -1));

// Flux leaving a cell with SH `sh` through face `face`, after the clamp and the no-gain scale.
float outflow(vec4 sh, int face) {
    float total = 0.0, mine = 0.0;
    for (int f = 0; f < 6; ++f) {
        float phi = uFaceA * sh.x + uFaceB * dot(sh.yzw, vec3(kFaces[f]));
        phi = uPositive != 0 ? max(0.0, phi) : phi;
        total += phi;
        mine = f == face ? phi : mine;
    }
    float energy = max(0.0, 6.0 * uFaceA * sh.x);
    return uPositive != 0 && total > energy ? mine * (energy / total) : mine;
}

void main() {
    ivec3 g = ivec3(gl_GlobalInvocationID);
    if (any(greaterThanEqual(g, ivec3(uDims.xy, 3 * uDims.z)))) return;
    int channel = g.z / uDims.z;
    ivec3 cell = ivec3(g.xy, g.z - channel * uDims.z);
    float s = uStream[channel];
    vec4 sh = (1.0 - s) * imageLoad(uSrc, g);
    for (int f = 0; f < 6; ++f) {
        ivec3 from = cell - kFaces[f];
        if (all(greaterThanEqual(from, ivec3(0))) && all(lessThan(from, uDims))) {
            // The face between from and cell is the + face of the lower of the two along axis f / 2.
            // kFaces[f] is the direction the light crosses the face in: even f towards +e_k.
            ivec3 lower = min(from, cell);
            float open = 1.0 - ((f & 1) == 0 ? imageLoad(uOcclusionPlus, lower) : imageLoad(uOcclusionMinus, lower))[f / 2];
            float phi = s * open * outflow(imageLoad(uSrc, from + ivec3(0, 0, channel * uDims.z)), f);
            sh += phi * vec4(0.28209479, uArriveBand1 * vec3(kFaces[f]));
        }
    }
    sh *= vec4(uKeepBand0[channel], vec3(uKeepBand1[channel]));
    imageStore(uDst, g, sh);
    imageStore(uAccum, g, imageLoad(uAccum, g) + sh);
}
