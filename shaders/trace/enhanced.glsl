// Enhanced sphere tracing (Keinert et al. 2014): over-relaxed steps omega * d; when two
// consecutive unbounding spheres do not overlap (|d_prev| + |d| < step) the step was too
// long: go back and continue with omega = 1. Termination on the screen-space error, the
// distance against the pixel footprint (uHitEps of it); the candidate with the smallest
// error is kept, so a ray that runs out of steps still reports its best point. The start
// (side, validation of a head start) is trace/start.glsl's.

uniform float uHitEps;
uniform int uMaxSteps;
uniform int uProjectHits;
uniform float uOmega;

#include "trace/start.glsl"

Trace traceRay(Ray r, float t0, float side, int validate) {
    if (t0 >= r.tmax) return Trace(t0, 0.0, 0, (side == 0.0) ? 1.0 : side);   // proven empty
    float omega = uOmega;
    float t = t0;
    float steps = 0.0;
    float signedRadius = traceFirst(r, t, side, validate, steps);
    float candidateT = t;
    float candidateError = 1e30;
    float previousRadius = 0.0;
    float stepLength = 0.0;
    for (int i = 1; i <= uMaxSteps; i++) {
        float radius = abs(signedRadius);
        bool sorFail = omega > 1.0 && (radius + previousRadius) < stepLength;
        if (sorFail) {
            stepLength -= omega * stepLength;     // the paper's listing: back inside the last sphere
            omega = 1.0;
        } else {
            stepLength = signedRadius * omega;
        }
        previousRadius = radius;
        float error = radius / footprint(r, t);
        if (!sorFail && error < candidateError) {
            candidateT = t;
            candidateError = error;
        }
        if (!sorFail && error < uHitEps) return Trace(projectHit(r, t, side, steps), steps, 1, side);
        if (t > r.tmax) return Trace(t, steps, 0, side);
        if (i == uMaxSteps) break;
        t += stepLength;
        signedRadius = side * map(r.ro + t * r.rd);
        steps += 1.0;
    }
    // out of steps: the best candidate, if it is within a pixel of a surface
    return Trace(candidateT, steps, candidateError < 1.0 ? 2 : 0, side);
}
