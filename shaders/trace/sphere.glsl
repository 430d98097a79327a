// Sphere tracing (Hart 1996): step by the distance until it falls below a fraction
// uHitEps of the pixel footprint. The start (side, validation of a head start) is
// trace/start.glsl's; the loop holds one evaluation per step and nothing else.

uniform float uHitEps;     // hit threshold, fraction of the pixel footprint
uniform int uMaxSteps;
uniform int uProjectHits;

#include "trace/start.glsl"

Trace traceRay(Ray r, float t0, float side, int validate) {
    if (t0 >= r.tmax) return Trace(t0, 0.0, 0, (side == 0.0) ? 1.0 : side);   // proven empty
    float t = t0;
    float steps = 0.0;
    float d = traceFirst(r, t, side, validate, steps);
    for (int i = 1; i <= uMaxSteps; i++) {
        if (d < uHitEps * footprint(r, t)) return Trace(projectHit(r, t, side, steps), steps, 1, side);
        t += d;
        if (t > r.tmax) return Trace(t, steps, 0, side);
        if (i == uMaxSteps) break;
        d = side * map(r.ro + t * r.rd);
        steps += 1.0;
    }
    return Trace(t, steps, 2, side);
}
