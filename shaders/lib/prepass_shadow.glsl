// Shadow rays of the pre-pass. A light's result is (t, res): the distance the low-res
// shadow ray travelled before it stopped, and its penumbra estimate so far. t is negative
// when the ray stopped at an occluder (hit, full attenuation, or closer than the early
// epsilon) and the full pass must trace on from there; positive when it reached the light.

// Sphere-trace the exact field from the head start to a quarter of the low-res footprint:
// the surface point the texel's shadow rays leave from.
float convergeLow(Ray r, float t, float side, inout float steps) {
    int i = 0;
    do {                        // (tested at the end of the body: see trace/sphere.glsl)
        float d = side * map(r.ro + t * r.rd);
        steps += 1.0;
        if (d < 0.25 * float(uLowFactor) * footprint(r, t) || t >= r.tmax) break;
        t += d;
    } while (++i < 64);
    return min(t, r.tmax);
}

#if PREPASS_SHADOW_LIGHTS > 0
// Toward light `light` from o (lifted off the surface with normal n by `lift`), as the
// full pass would, with an early exit on full attenuation and an early stop near an
// occluder once clear of the ray's own surface.
vec2 prepassShadowTrace(LightSample s, vec3 o, float lift, float eps, float slope, float earlyEps,
                        inout float steps);

vec2 prepassShadow(int light, vec3 o, vec3 n, float lift, float eps, float slope, float earlyEps,
                   inout float steps) {
    LightSample s = lightSample(light, o);
    // facing away here says nothing about the texel's other pixels: let them trace
    if (!s.shadows || dot(n, s.L) <= 0.0 || max(s.E.r, max(s.E.g, s.E.b)) <= 0.0) return vec2(-lift, 1.0);
#if CULL
    uvec4 texelMask = gMask;
    gMask = cullMask(makeCone(o, s.L, s.dist, eps, 1.0 / max(s.k, 1e-6)));
    loadNodes(gMask);
#endif
    vec2 v = prepassShadowTrace(s, o, lift, eps, slope, earlyEps, steps);
#if CULL
    gMask = texelMask;
#endif
    return v;
}

vec2 prepassShadowTrace(LightSample s, vec3 o, float lift, float eps, float slope, float earlyEps,
                        inout float steps) {
    float k = s.k / slope;
    float guard = 4.0 * earlyEps;
    float res = 1.0;
    float ph = 1e20;
    float t = lift;
    if (t >= s.dist) return vec2(s.dist, res);
    int i = 0;
    do {                        // (tested at the end of the body: see trace/sphere.glsl)
        float h = map(o + s.L * t);
        steps += 1.0;
        if (h < eps) return vec2(-t, res);
        float y = h * h / (2.0 * ph);
        float d = sqrt(max(0.0, h * h - y * y));
        if (t - y > 0.0) res = min(res, k * d / (t - y));
        if (res <= uShadowCutoff) return vec2(-t, res);
        if (h < earlyEps && t > guard) return vec2(-t, res);
        ph = h;
        t += h;
        if (t >= s.dist) return vec2(s.dist, res);
    } while (++i < uShadowMaxSteps);
    return vec2(-t, res);
}
#endif
