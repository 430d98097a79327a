// Sphere tracing (Hart 1996): step by the distance until it falls below a fraction
// uHitEps of the pixel footprint. The start (side, validation of a head start) is
// trace/start.glsl's. The loop holds one evaluation per step, and tests right after it, at
// the end of the body: on llvmpipe a loop runs its body once more, masked, after its last
// lane leaves at the top (README: where the time goes), so a loop that tests at the top pays
// an evaluation per SIMD group for nothing.

uniform float uHitEps;     // hit threshold, fraction of the pixel footprint
uniform int uMaxSteps;

#include "trace/start.glsl"

Trace traceRay(Ray r, float t0, float side, int validate) {
    if (t0 >= r.tmax) return Trace(t0, 0.0, 0, (side == 0.0) ? 1.0 : side);   // proven empty
    float t = t0;
    float steps = 0.0;
    float d = traceFirst(r, t, side, validate, steps);
    if (d < uHitEps * footprint(r, t)) return Trace(t, steps, 1, side);
    int i = 1;
    if (uMaxSteps > 1) do {
        t += d;
        if (t > r.tmax) return Trace(t, steps, 0, side);
        d = side * map(r.ro + t * r.rd);
        steps += 1.0;
        if (d < uHitEps * footprint(r, t)) return Trace(t, steps, 1, side);
    } while (++i < uMaxSteps);
    t += d;
    return Trace(t, steps, (t > r.tmax) ? 0 : 2, side);
}
