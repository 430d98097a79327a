// Auto-relaxed sphere tracing (Ban & Valasek 2023): the slope m of the field along the
// ray is estimated from the accepted steps (exponential average, weight uRelaxB), and the
// next step is omega * d with omega = 2 / (1 - m), the largest step whose unbounding
// sphere still overlaps the current one on a surface of that slope; omega is capped at
// uOmegaMax. A step whose spheres do not overlap is rejected: the ray stays, forgets the
// slope and takes a plain sphere-tracing step. So no surface can lie in a skipped gap,
// and the hit test is sphere tracing's (a fraction uHitEps of the pixel footprint).
// The start (side, validation of a head start) is trace/start.glsl's; the loop tests at
// the end of its body, after the evaluation (see trace/sphere.glsl).

uniform float uRelaxB;
uniform float uOmegaMax;

#include "trace/start.glsl"

// (the prologue, the start and its first hit test, is the same in every tracer on purpose: each
// traceRay reads whole, as its algorithm, and a shared macro would hide its early returns)
Trace traceRay(Ray r, float t0, float side, int validate) {
    if (t0 >= r.tmax) return provenEmpty(t0, side);
    float t = t0;
    float steps = 0.0;
    float d = traceFirst(r, t, side, validate, steps);
    if (hitAt(r, t, d)) return Trace(t, steps, SDF_TRACE_HIT, side);
    if (t + d > r.tmax) return Trace(t + d, steps, SDF_TRACE_MISS, side);
    float m = -1.0;
    float z = d;
    int i = 1;
    if (uMaxSteps > 1) do {
        float T = t + z;
        float D = side * mapRay(r.ro + T * r.rd);
        steps += 1.0;
        if (z > abs(D) + d) {
            m = -1.0;                                 // the spheres do not overlap: back off
        } else {
            m = (1.0 - uRelaxB) * m + uRelaxB * (D - d) / max(T - t, 1e-12);
            t = T;
            d = D;
        }
        float omega = clamp(2.0 / max(1.0 - m, 1e-6), 1.0, uOmegaMax);
        z = max(d * omega, 0.0);
        ITERS(1);
        if (hitAt(r, t, d)) return Trace(t, steps, SDF_TRACE_HIT, side);
        if (t + d > r.tmax) return Trace(t + d, steps, SDF_TRACE_MISS, side);
    } while (++i < uMaxSteps && ITERS_LEFT());
    gCapped = gCapped || !ITERS_LEFT();
    return Trace(t, steps, SDF_TRACE_STEP_LIMIT, side);
}
