// Soft shadows by the improved penumbra estimate (after Quilez and Aaltonen): the
// distance to the ray's closest approach is estimated from two consecutive unbounding
// spheres, which removes the banding of the plain k * h / t estimate.

#if SHADOWS
// Soft shadow toward a light at distance tmax; k is the hardness (distance over light
// radius, or 1 / tan of a sun's half angle). `res` enters as the estimate of what came
// before tmin (1 when tracing from the surface) and the march stops once it falls below
// `cutoff` (0: never). Counts its evaluations into steps.
// Where t reaches skipFrom it jumps to skipTo (a stretch known to be clear of everything within
// reach of the penumbra: start/headstart.glsl), and is done if that is past tmax.
float softShadowSkipping(vec3 ro, vec3 rd, float tmin, float tmax, float k, float eps, float cutoff,
                         float skipFrom, float skipTo, inout float steps) {
    float res = 1.0;
    float ph = 1e20;
    float t = tmin;
    int i = 0;
    if (t < tmax) do {              // (tested at the end of the body: see trace/sphere.glsl)
        if (t >= skipFrom) {
            t = max(t, skipTo);
            ph = 1e20;
            skipFrom = 1e30;
            if (t >= tmax) break;
        }
        float h = map(ro + rd * t);
        steps += 1.0;
        if (h < eps) return 0.0;
        float y = h * h / (2.0 * ph);
        float d = sqrt(max(0.0, h * h - y * y));
        // where the closest approach the two spheres imply lies behind the ray's origin (a
        // ray leaving a surface), this sample says nothing about what lies ahead: skip it
        if (t - y > 0.0) res = min(res, k * d / (t - y));
        if (res <= cutoff) return 0.0;
        ph = h;
        t += h;
    } while (++i < uShadowMaxSteps && t < tmax);
    res = clamp(res, 0.0, 1.0);
    return res * res * (3.0 - 2.0 * res);
}

float softShadow(vec3 ro, vec3 rd, float tmin, float tmax, float k, float eps, inout float steps) {
    return softShadowSkipping(ro, rd, tmin, tmax, k, eps, 0.0, 1e30, 1e30, steps);
}
#endif
