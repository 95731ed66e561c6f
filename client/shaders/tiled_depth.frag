#version 300 es
// Depth pre-pass of the tiled baseline (thesis §5.2, step 1): writes each sample's view depth so the
// CPU can bound every tile in depth. Float targets are not colour-renderable in core ES 3.0
// (GL_EXT_color_buffer_float is needed); without it the depth is packed into RGBA8 as 24-bit fixed point
// of log depth, as the thesis' ES 2.0 client packed into 8-bit textures (§5.2, step 2).
precision highp float;

uniform bool uPacked;
uniform float uLogNear;     // ln(near)
uniform float uInvLogRange; // 1 / ln(far / near)

in vec3 vWorldPosition;
in vec3 vNormal;
in vec3 vAlbedo;
in float vViewDepth;

layout(location = 0) out vec4 fragColor;

void main() {
    if (!uPacked) {
        fragColor = vec4(vViewDepth, 1.0, 0.0, 1.0);  // G = 1 marks covered samples (cleared to 0)
        return;
    }
    float t = clamp((log(max(vViewDepth, 1e-30)) - uLogNear) * uInvLogRange, 0.0, 1.0);
    float q = floor(t * 16777215.0 + 0.5);
    float hi = floor(q / 65536.0);
    float mid = floor((q - hi * 65536.0) / 256.0);
    float lo = q - hi * 65536.0 - mid * 256.0;
    fragColor = vec4(hi / 255.0, mid / 255.0, lo / 255.0, 1.0);  // A = 1 marks covered samples
}
