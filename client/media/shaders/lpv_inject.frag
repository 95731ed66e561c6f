// #version is prepended. Adds the injected lobe (lpv_inject.vert) into the state and the accumulated
// volume; additive blending sums the texels that share a cell.
flat in vec4 vSh;
layout(location = 0) out vec4 oState;
layout(location = 1) out vec4 oAccum;
void main() {
    oState = vSh;
    oAccum = vSh;
}
