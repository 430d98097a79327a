// Shading: tetrahedron normals, Lambert plus a normalised Blinn-Phong lobe, soft shadows
// from every light (improved penumbra estimate), sky light, optional AO and fog. All
// linear; display encoding happens when a PNG is written.


uniform vec3 uWorldColor;      // world colour times strength: background, sky light, fog
uniform float uFogDensity;     // 1/m

#if AO
// Ambient occlusion from five samples along the normal, out to uAODistance metres: a
// point in a right-angled corner comes out at about one half.
uniform float uAODistance;

float ambientOcclusion(vec3 p, vec3 n) {
    float occ = 0.0;
    float weight = 1.0;
    int i = uZero;
    do {
        float h = uAODistance * (0.02 + 0.98 * float(i) / 4.0);
        occ += (h - map(p + h * n)) * weight;
        weight *= 0.95;
    } while (++i < 5);
    return clamp(1.0 - 0.2 * occ / uAODistance, 0.0, 1.0);
}
#endif

// Radiance leaving p toward the eye (direction v), for material m (rgb, roughness). Shadow
// rays start `lift` metres out along the normal and count a hit below eps (field units).
// `slope` is the field's gradient length at p: the penumbra estimate wants distances, and a
// bound field (a terrain at step factor 0.3) would read three times too dark without it.
vec3 shade(vec3 p, vec3 n, vec3 v, vec4 m, float eps, float lift, float slope, inout float shadowSteps) {
    vec3 albedo = m.rgb;
    float rough = clamp(m.a, 0.02, 1.0);
    float shininess = 2.0 / (rough * rough * rough * rough) - 2.0;
    float occlusion = 1.0;
#if CULL
    uvec4 tileMask = gMask;         // the primary rays' slots; shadow rays and AO reach others
#endif
#if AO
#if CULL
    gMask = cullMask(Ball(p, uAODistance + eps));
    loadNodes(gMask);
#endif
    occlusion = ambientOcclusion(p, n);
#if CULL
    gMask = tileMask;
#endif
#endif
    // sky light: the world colour from above, a third of it bounced back from below
    vec3 col = albedo * uWorldColor * (0.66 + 0.34 * n.z) * occlusion;
#if NUM_LIGHTS > 0
#if SHADOWS && defined(SHADOWS_BEGIN)
    SHADOWS_BEGIN();        // what the method's start reads once per shading point (start/headstart.glsl)
#endif
    int i = 0;
    do {
        LightSample s = lightSample(i, p);
        float ndl = dot(n, s.L);
        if (ndl <= 0.0 || max(s.E.r, max(s.E.g, s.E.b)) <= 0.0) continue;
        float visibility = 1.0;
#if SHADOWS
        if (s.shadows) {
#if CULL
            // the shadow ray and its penumbra: within eps of the ray, or 1 / hardness of the way along
            gMask = cullMask(makeCone(p + n * lift, s.L, s.dist, eps, 1.0 / max(s.k, 1e-6)));
            loadNodes(gMask);
#endif
            visibility = shadowVisibility(i, p + n * lift, s.L, lift, s.dist, s.k / slope, eps, shadowSteps);
#if CULL
            gMask = tileMask;
#endif
        }
#endif
        vec3 h = safeNormalize(s.L + v);
        float spec = 0.04 * (shininess + 8.0) / (8.0 * SDF_PI) * pow(max(dot(n, h), 0.0), shininess);
        col += (albedo / SDF_PI + spec) * s.E * ndl * visibility;
    } while (++i < NUM_LIGHTS);
#endif
    return col;
}

vec3 applyFog(vec3 col, float t) {
#if FOG
    col = mix(uWorldColor, col, exp(-uFogDensity * t));
#endif
    return col;
}
