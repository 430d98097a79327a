// Shading: tetrahedron normals, Lambert plus a normalised Blinn-Phong lobe, soft shadows
// from every light (improved penumbra estimate), sky light, optional AO and fog. All
// linear; display encoding happens when a PNG is written.

#define PI 3.14159265358979

uniform vec3 uWorldColor;      // world colour times strength: background, sky light, fog
uniform float uFogDensity;     // 1/m
uniform float uShadowTMax;     // how far a shadow ray toward a sun travels
uniform float uShadowHardnessMax;

vec3 safeNormalize(vec3 v) {
    float l = length(v);
    return (l > 1e-30) ? v / l : vec3(0.0, 0.0, 1.0);
}

// Four evaluations on a tetrahedron of radius h around p. `slope` receives the field's
// gradient length there (sum e_i f(p + h e_i) = 4/3 h grad f): 1 for an exact field, the
// step factor for a bound, which is what converts field values into distances.
vec3 calcNormal(vec3 p, float h, out float slope) {
    vec3 n = vec3(0.0);
    for (int i = uZero; i < 4; i++) {
        vec3 e = 0.5773502692 * (2.0 * vec3(float(((i + 3) >> 1) & 1), float((i >> 1) & 1), float(i & 1)) - 1.0);
        n += e * map(p + e * h);
    }
    slope = length(n) * 0.75 / h;
    return safeNormalize(n);
}

// Ambient occlusion from five samples along the normal, out to uAODistance metres: a
// point in a right-angled corner comes out at about one half.
uniform float uAODistance;

float ambientOcclusion(vec3 p, vec3 n) {
    float occ = 0.0;
    float weight = 1.0;
    for (int i = uZero; i < 5; i++) {
        float h = uAODistance * (0.02 + 0.98 * float(i) / 4.0);
        occ += (h - map(p + h * n)) * weight;
        weight *= 0.95;
    }
    return clamp(1.0 - 0.2 * occ / uAODistance, 0.0, 1.0);
}

// One light's contribution: direction to it, distance, irradiance at normal incidence, hardness.
struct LightSample { vec3 L; float dist; vec3 E; float k; bool shadows; };

LightSample lightSample(int i, vec3 p) {
    int b = LIGHT_BASE + i * LIGHT_TEXELS;
    vec4 l0 = D(b), l1 = D(b + 1), l2 = D(b + 2), l3 = D(b + 3);
    int type = int(l0.w + 0.5);
    LightSample s;
    s.shadows = l2.w > 0.5;
#if HAS_SUN
    if (type == 0) {
        s.L = -l1.xyz;
        s.dist = uShadowTMax;
        s.E = l2.rgb;
        s.k = min(1.0 / max(l3.z, 1e-12), uShadowHardnessMax);
        return s;
    }
#endif
    vec3 dl = l0.xyz - p;
    s.dist = max(length(dl), 1e-9);
    s.L = dl / s.dist;
    s.k = min(s.dist / max(l1.w, 1e-12), uShadowHardnessMax);
    s.E = l2.rgb / (4.0 * PI * s.dist * s.dist);
#if HAS_SPOT
    if (type == 2) {
        float cosOuter = l3.x;
        float x = dot(-s.L, l1.xyz);
        float blend = max(l3.y * (1.0 - cosOuter), 1e-6);
        s.E *= smoothstep(0.0, 1.0, (x - cosOuter) / blend);
    }
#endif
#if HAS_AREA
    if (type == 3) {
        s.E = l2.rgb / (PI * s.dist * s.dist) * max(dot(-s.L, l1.xyz), 0.0);
    }
#endif
    return s;
}

// Radiance leaving p toward the eye (direction v), for material m (rgb, roughness). Shadow
// rays start `lift` metres out along the normal and count a hit below eps (field units).
// `slope` is the field's gradient length at p: the penumbra estimate wants distances, and a
// bound field (a terrain at step factor 0.3) would read three times too dark without it.
vec3 shade(vec3 p, vec3 n, vec3 v, vec4 m, float eps, float lift, float slope, inout float shadowSteps) {
    vec3 albedo = m.rgb;
    float rough = clamp(m.a, 0.02, 1.0);
    float shininess = 2.0 / (rough * rough * rough * rough) - 2.0;
    float occlusion = 1.0;
#if AO
    occlusion = ambientOcclusion(p, n);
#endif
    // sky light: the world colour from above, a third of it bounced back from below
    vec3 col = albedo * uWorldColor * (0.66 + 0.34 * n.z) * occlusion;
#if NUM_LIGHTS > 0
    for (int i = 0; i < NUM_LIGHTS; i++) {
        LightSample s = lightSample(i, p);
        float ndl = dot(n, s.L);
        if (ndl <= 0.0 || max(s.E.r, max(s.E.g, s.E.b)) <= 0.0) continue;
        float visibility = 1.0;
#if SHADOWS
        if (s.shadows) {
            visibility = shadowVisibility(p + n * lift, s.L, lift, s.dist, s.k / slope, eps, shadowSteps);
        }
#endif
        vec3 h = safeNormalize(s.L + v);
        float spec = 0.04 * (shininess + 8.0) / (8.0 * PI) * pow(max(dot(n, h), 0.0), shininess);
        col += (albedo / PI + spec) * s.E * ndl * visibility;
    }
#endif
    return col;
}

vec3 applyFog(vec3 col, float t) {
#if FOG
    col = mix(uWorldColor, col, exp(-uFogDensity * t));
#endif
    return col;
}
