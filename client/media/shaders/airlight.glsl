// Single-scattering airlight of one point/spot light in a homogeneous isotropic medium (thesis §3,
// Sun et al. 2005), a line-by-line float transliteration of lw::airlightIntegral<float> in
// shared/medium.h (see there for the derivation): tests/media compare the two. With AIRLIGHT_TABLE
// defined, the tail comes from a table (lw::airlightIntegralWith and AirlightTable::lookup).
// Version-less: prepended to light_volume.frag, ray_march.frag and airlight_unshadowed.frag after the
// #version line, and assembled at build time into the ES 3.0 client's light_volume.frag (client/CMakeLists.txt).

const float kPi = 3.14159265358979;
const float kAirlightMinDistance = 1e-3;  // kAirlightMinDistanceMeters: rays through the light

vec2 cmul(vec2 a, vec2 b) { return vec2(a.x * b.x - a.y * b.y, a.x * b.y + a.y * b.x); }
vec2 cdiv(vec2 a, vec2 b) { return vec2(a.x * b.x + a.y * b.y, a.y * b.x - a.x * b.y) / dot(b, b); }

#ifdef AIRLIGHT_TABLE
// airlightTail(T, a) = Im[exp(z) E1(z)], z = T (a - i), from shared/airlight_table.h's table (the twin of
// AirlightTable::lookup; see there for the axes and the stored ratio): one filtered fetch.
uniform sampler2D uAirlightTable;  // R32F, linear filtering
float airlightTail(float T, float a) {
    float phi = atan(1.0, a);
    float q = 1.0 + a * a;
    float c = pow(T * sqrt(q), 1.0 / 3.0);
    vec2 size = vec2(textureSize(uAirlightTable, 0));
    vec2 xy = clamp(vec2(phi / (0.5 * kPi), c / (1.0 + c)), 0.0, 1.0);
    float ratio = textureLod(uAirlightTable, (xy * (size - 1.0) + 0.5) / size, 0.0).r;
    return ratio * phi / (1.0 + phi * T * q);
}
#else
// exp(z) E1(z), Re z >= 0: series below |z| = 2, fixed-depth continued fraction above (depths as in
// detail::expE1<float>).
vec2 expE1(vec2 z) {
    float r = length(z);
    if (r < 2.0) {
        vec2 term = vec2(1.0, 0.0);
        vec2 sum = vec2(0.0);
        for (int k = 1; k <= 20; ++k) {
            term = cmul(term, -z) / float(k);
            sum += term / float(k);
        }
        vec2 logz = vec2(log(r), atan(z.y, z.x));
        return cmul(exp(z.x) * vec2(cos(z.y), sin(z.y)), vec2(-0.5772156649015329, 0.0) - logz - sum);
    }
    int depth = r < 3.0 ? 24 : (r < 6.0 ? 16 : (r < 10.0 ? 12 : 8));
    vec2 f = vec2(0.0);
    for (int k = depth; k >= 1; --k) f = cdiv(vec2(float(k * k), 0.0), z + vec2(float(2 * k + 1), 0.0) - f);
    return cdiv(vec2(1.0, 0.0), z + vec2(1.0, 0.0) - f);
}

// Im[exp(z) E1(z)] at z = T (a - i): lw::airlightTail.
float airlightTail(float T, float a) { return expE1(vec2(T * a, -T)).y; }
#endif

// Int_{t0}^{t1} exp(-beta (t + d)) / d^2 dt, d = sqrt(h^2 + (t - tc)^2); t1 finite here (callers cut
// at the range sphere).
float airlightIntegral(float beta, float tc, float h, float t0, float t1) {
    if (!(t1 > t0) || !(h > 0.0)) return 0.0;
    float s0 = t0 - tc;
    float d0 = sqrt(h * h + s0 * s0);
    float a0 = s0 < 0.0 ? h / (d0 - s0) : (s0 + d0) / h;
    float e0 = t0 + d0;
    float s1 = t1 - tc;
    float d1 = sqrt(h * h + s1 * s1);
    float w = (t1 - t0) * (1.0 + (s1 + s0) / (d1 + d0)) / h;
    float scale = 2.0 / h * exp(-beta * e0);
    float T = beta * h;
    float j;
    if (w <= 0.5 && T * w <= 1.0) {
        const float x[4] = float[4](0.1834346424956498, 0.5255324099163290, 0.7966664774136267, 0.9602898564975363);
        const float wt[4] = float[4](0.3626837833783620, 0.3137066458778873, 0.2223810344533745, 0.1012285362903763);
        j = 0.0;
        float halfW = 0.5 * w;
        for (int i = 0; i < 4; ++i) {
            float um = halfW * (1.0 - x[i]);
            float up = halfW * (1.0 + x[i]);
            j += wt[i] * (exp(-T * um) / (1.0 + (a0 + um) * (a0 + um)) + exp(-T * up) / (1.0 + (a0 + up) * (a0 + up)));
        }
        j *= halfW;
    } else if (T < 1e-30) {
        j = atan(w, 1.0 + a0 * (a0 + w));
    } else {
        j = airlightTail(T, a0);
        float decay = exp(-T * w);
        if (decay > 0.0) j -= decay * airlightTail(T, a0 + w);
        j = max(j, 0.0);
    }
    return scale * j;
}

// One light as the volumetric passes see it.
uniform vec3 uLightPosition;
uniform vec3 uLightCoefficient;  // intensity * sigma_s / (4 pi) [W/(m^3 sr^2)... per unit integral]
uniform vec3 uBeta;              // extinction [1/m]
uniform bool uGreyBeta;          // all three channels equal: one integral instead of three
uniform float uLightRange;

// Airlight reaching `eye` from [0, t1] of the ray eye + t dir, cut at the light's range sphere.
vec3 airlightFromEye(vec3 eye, vec3 dir, float t1) {
    vec3 toLight = uLightPosition - eye;
    float tc = dot(toLight, dir);
    float hTrue = length(cross(toLight, dir));  // cross, not toLight - tc dir: no cancellation near the axis
    if (hTrue >= uLightRange) return vec3(0.0);
    float halfChord = sqrt((uLightRange - hTrue) * (uLightRange + hTrue));
    float a = max(0.0, tc - halfChord);
    float b = min(t1, tc + halfChord);
    if (!(b > a)) return vec3(0.0);
    float h = max(hTrue, kAirlightMinDistance);
    // One call site in a loop whose trip count is a uniform, not three inlined calls: each inlined copy
    // of airlightIntegral brings four loops (two series, two continued fractions), and LLVM's loop
    // passes in llvmpipe grow superlinearly with their number in one function (three copies behind a
    // discard took minutes to compile). A grey medium runs the loop once.
    vec3 result = vec3(0.0);
    int channels = uGreyBeta ? 1 : 3;
    for (int c = 0; c < channels; ++c) result[c] = airlightIntegral(uBeta[c], tc, h, a, b);
    if (uGreyBeta) result = vec3(result.x);
    return uLightCoefficient * result;
}
