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
// two cells take their share of the flux crossing it in its direction, the flux a wall meets (outflow).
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
// uOcclusionMinus moved to the cell whose -e_k faces they are: per cell, the covered share of its -x,
// -y, -z faces for light leaving it through them.
layout(rgba32f, binding = 5) uniform readonly image3D uLeavingMinus;
uniform ivec3 uDims;
uniform vec3 uStream;
uniform vec3 uKeepBand0;
uniform vec3 uKeepBand1;
uniform float uFaceA;
uniform float uFaceB;
uniform float uArriveBand1;
uniform int uPositive;  // 0: the naive baseline's linear flux, neither clamped nor scaled
uniform float uCoveredBand0;  // band-0 weight of the flux into a covered face (lpv.cpp: kCoveredBand0; 1 naive)

const ivec3 kFaces[6] = ivec3[6](ivec3(1, 0, 0), ivec3(-1, 0, 0), ivec3(0, 1, 0), ivec3(0, -1, 0), ivec3(0, 0, 1), ivec3(0, 0, -1));

// Flux leaving a cell with SH `sh` through face `face`, after the clamp and the no-gain scale.
//
// Walls take the light that meets them. The flux through an open face is the light in that face's
// sixth of the sphere, band 0 uFaceA = 4 pi / 6 Y00: the rest of the light moving towards the face
// leaves through the side faces and reaches the same plane from the next cell. A wall does not
// give it back: everything in the hemisphere facing it meets it within a few cells, cosine-weighted,
// band 0 pi Y00 = 1.5 uFaceA (the irradiance of lpv_surface.frag), band 1 the same uFaceB. So the
// covered share of a face takes its flux with band 0 weighted by uCoveredBand0 = 1.5, and the no-gain
// scale takes the difference from the cell's other faces. With the open face's flux, a wall took 2/3
// of the light of an isotropic field that it takes (Marshak's partial current, phi / 4 per unit area
// and time, against phi / 6): the light stayed in the medium beside the walls, and in a thin medium,
// where most light meets a wall before it scatters again, the fluence within half a metre of the fog
// hall's walls came out 1.97x (16^3) and 1.54x (32^3) a Monte Carlo estimate's, 1.2-1.4x in its middle
// (1.71x and 1.37x with the wall's flux; fog's image against the path tracer 1.83 -> 1.50 and
// 1.44 -> 1.23). Positive and never gaining, as before: the weight only moves light from the open faces
// to the covered one, whose share is lost.
// The covered shares of the cell's six faces for light leaving it: uOcclusionPlus at the cell holds
// its +e_k faces', uLeavingMinus its -e_k faces' (lpv.cpp; the volumes' texel c + 1 holds cell c).
float outflow(vec4 sh, ivec3 cell, int face) {
    vec3 plus = imageLoad(uOcclusionPlus, cell + 1).xyz, minus = imageLoad(uLeavingMinus, cell + 1).xyz;
    float total = 0.0, mine = 0.0;
    for (int f = 0; f < 6; ++f) {
        float covered = ((f & 1) == 0 ? plus : minus)[f / 2];
        float band0 = 1.0 + (uCoveredBand0 - 1.0) * covered;
        float phi = band0 * uFaceA * sh.x + uFaceB * dot(sh.yzw, vec3(kFaces[f]));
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
            vec4 blockers = (f & 1) == 0 ? imageLoad(uOcclusionPlus, lower + 1) : imageLoad(uOcclusionMinus, lower + 1);
            float open = 1.0 - blockers[f / 2];
            float phi = s * open * outflow(imageLoad(uSrc, from + ivec3(0, 0, channel * uDims.z)), from, f);
            sh += phi * vec4(0.28209479, uArriveBand1 * vec3(kFaces[f]));
        }
    }
    sh *= vec4(uKeepBand0[channel], vec3(uKeepBand1[channel]));
    imageStore(uDst, g, sh);
    imageStore(uAccum, g, imageLoad(uAccum, g) + sh);
}
