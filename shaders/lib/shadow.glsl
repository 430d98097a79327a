// Soft shadows by the improved penumbra estimate (after Quilez and Aaltonen): the
// distance to the ray's closest approach is estimated from two consecutive unbounding
// spheres, which removes the banding of the plain k * h / t estimate.

#if SHADOWS
// SHADOW_COUNT (diagnostics only: addon/eval/shadow_budget.py; 0 in every real build) counts
// only some of the evaluations: 1 those of a ray with a clear stretch to skip, before it skips
// (its own stretch off its surface), 2 those of such a ray after the skip, 3 those of a ray
// with no stretch to skip. 1 + 2 + 3 = 0.
#ifndef SHADOW_COUNT
#define SHADOW_COUNT 0
#endif

// Soft shadow toward a light at distance tmax; k is the hardness (distance over light
// radius, or 1 / tan of a sun's half angle). `res` enters as the estimate of what came
// before tmin (1 when tracing from the surface) and the march stops once it falls below
// `cutoff` (0: never). Counts its evaluations into steps.
// Where t reaches skipFrom it jumps to skipTo (a stretch known to be clear of everything within
// reach of the penumbra: start/headstart.glsl), and is done if that is past tmax; skipFrom
// SDF_FAR: nothing to skip (or skipped already).
float softShadowSkipping(vec3 ro, vec3 rd, float tmin, float tmax, float k, float eps, float cutoff,
                         float skipFrom, float skipTo, inout float steps) {
    float res = 1.0;
    float ph = 1e20;
    float t = tmin;
#if SHADOW_COUNT
    bool skips = skipFrom < SDF_FAR;
#endif
    int i = 0;
    if (t < tmax) do {              // (tested at the end of the body: see trace/sphere.glsl)
        if (t >= skipFrom) {
            t = max(t, skipTo);
            ph = 1e20;
            skipFrom = SDF_FAR;
            if (t >= tmax) break;
        }
        float h = map(ro + rd * t);
#if SHADOW_COUNT == 0
        steps += 1.0;
#elif SHADOW_COUNT == 1
        steps += (skips && skipFrom < SDF_FAR) ? 1.0 : 0.0;
#elif SHADOW_COUNT == 2
        steps += (skips && skipFrom >= SDF_FAR) ? 1.0 : 0.0;
#else
        steps += skips ? 0.0 : 1.0;
#endif
        if (h < eps) return 0.0;
        // the closest approach the two spheres imply; a field that bounds the distance from below but
        // jumps (FIELD_CONTINUOUS 0: a terrain's or a warp's cheap bound, an instanced program's cell
        // lists) can grow by more than the step, h >= 2 ph, where the spheres imply nothing and would
        // say "in full shadow": there the plain estimate (a continuous field never gets there)
#if FIELD_CONTINUOUS
        float y = h * h / (2.0 * ph);
#else
        float y = (h < 2.0 * ph) ? h * h / (2.0 * ph) : 0.0;
#endif
        float d = sqrt(max(0.0, h * h - y * y));
        // where the closest approach the two spheres imply lies behind the ray's origin (a
        // ray leaving a surface), this sample says nothing about what lies ahead: skip it
        if (t - y > 0.0) res = min(res, k * d / (t - y));
        if (res <= cutoff) return 0.0;
        ph = h;
        t += h;
        ITERS(1);
    } while (++i < uShadowMaxSteps && t < tmax && ITERS_LEFT());
    gCapped = gCapped || !ITERS_LEFT();
    res = clamp(res, 0.0, 1.0);
    return res * res * (3.0 - 2.0 * res);
}

float softShadow(vec3 ro, vec3 rd, float tmin, float tmax, float k, float eps, inout float steps) {
    return softShadowSkipping(ro, rd, tmin, tmax, k, eps, 0.0, SDF_FAR, SDF_FAR, steps);
}
#endif
