// #version is prepended. Injects the reflective shadow map into the LPV (thesis §3.2, Paper III; Kaplanyan
// and Dachsbacher 2010): every RSM texel is one point (gl_VertexID), a surface element reflecting flux
// Phi about its normal n, placed half a cell along n (so that it lands in the medium in front of the
// surface, not in the cell behind it) and clamped into the grid (no flux is lost at the border). It
// arrives as a clamped-cosine lobe about n of energy Phi, per volume of the cell: band 0
// Phi / (2 sqrt(pi)) / h^3, band 1 n Phi / sqrt(3 pi) / h^3, the same lobe the propagation sends
// through a face. One draw per layer (z slice of one colour channel): a core GL 4.5 vertex shader
// cannot pick its layer, so points of other layers are moved outside the clip volume.
uniform sampler2D uRsmPosition;
uniform sampler2D uRsmNormal;
uniform sampler2D uRsmFlux;
uniform ivec3 uDims;
uniform vec3 uOrigin;
uniform float uCellSize;
uniform int uLayer;  // z + channel * dims.z
flat out vec4 vSh;
void main() {
    int n = textureSize(uRsmPosition, 0).x;
    ivec2 texel = ivec2(gl_VertexID % n, gl_VertexID / n);
    vec4 p = texelFetch(uRsmPosition, texel, 0);
    vec3 normal = texelFetch(uRsmNormal, texel, 0).xyz;
    int channel = uLayer / uDims.z;
    float phi = texelFetch(uRsmFlux, texel, 0)[channel];
    ivec3 cell = clamp(ivec3(floor((p.xyz + 0.5 * uCellSize * normal - uOrigin) / uCellSize)), ivec3(0), uDims - 1);
    bool mine = p.w > 0.5 && phi > 0.0 && cell.z + channel * uDims.z == uLayer;
    vSh = phi / (uCellSize * uCellSize * uCellSize) * vec4(0.28209479, 0.32573501 * normal);
    gl_Position = mine ? vec4((vec2(cell.xy) + 0.5) / vec2(uDims.xy) * 2.0 - 1.0, 0.0, 1.0) : vec4(2.0, 2.0, 2.0, 1.0);
    gl_PointSize = 1.0;
}
