// Sphere tracing (Hart 1996): step by the distance until it falls below a fraction
// uHitEps of the pixel footprint. The start (side, validation of a head start) is
// trace/start.glsl's. The loop holds one evaluation per step, and tests right after it, at
// the end of the body: on llvmpipe a loop runs its body once more, masked, after its last
// lane leaves at the top (README: where the time goes), so a loop that tests at the top pays
// an evaluation per SIMD group for nothing.

#include "trace/start.glsl"

// (the prologue, the start and its first hit test, is the same in every tracer on purpose: each
// traceRay reads whole, as its algorithm, and a shared macro would hide its early returns)
Trace traceRay(Ray r, float t0, float side, int validate) {
    if (t0 >= r.tmax) return provenEmpty(t0, side);
    float t = t0;
    float steps = 0.0;
    float d = traceFirst(r, t, side, validate, steps);
    if (hitAt(r, t, d)) return Trace(t, steps, SDF_TRACE_HIT, side);
    int i = 1;
    if (uMaxSteps > 1) do {
        t += d;
        if (t > r.tmax) return Trace(t, steps, SDF_TRACE_MISS, side);
        d = side * mapRay(r.ro + t * r.rd);
        steps += 1.0;
        ITERS(1);
        if (hitAt(r, t, d)) return Trace(t, steps, SDF_TRACE_HIT, side);
    } while (++i < uMaxSteps && ITERS_LEFT());
    gCapped = gCapped || !ITERS_LEFT();
    t += d;
    return Trace(t, steps, (t > r.tmax) ? SDF_TRACE_MISS : SDF_TRACE_STEP_LIMIT, side);
}
