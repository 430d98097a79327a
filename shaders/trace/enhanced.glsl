// Enhanced sphere tracing (Keinert et al. 2014): over-relaxed steps omega * d; when two
// consecutive unbounding spheres do not overlap (|d_prev| + |d| < step) the step was too
// long: go back and continue with omega = 1. Termination on the screen-space error, the
// distance against the pixel footprint (uHitEps of it); the candidate with the smallest
// error is kept, so a ray that runs out of steps still reports its best point. The start
// (side, validation of a head start) is trace/start.glsl's; the loop tests at the end of
// its body, after the evaluation (see trace/sphere.glsl).

uniform float uOmega;

#include "trace/start.glsl"

struct Enhanced { float omega; float t; float candidateT; float candidateError; float previousRadius;
                  float stepLength; };

// Takes the field at s.t: 1 on a hit, 0 past the far end, -1 to go on (s.stepLength set).
int enhancedUpdate(inout Enhanced s, Ray r, float signedRadius) {
    float radius = abs(signedRadius);
    bool sorFail = s.omega > 1.0 && (radius + s.previousRadius) < s.stepLength;
    if (sorFail) {
        s.stepLength -= s.omega * s.stepLength;     // the paper's listing: back inside the last sphere
        s.omega = 1.0;
    } else {
        s.stepLength = signedRadius * s.omega;
    }
    s.previousRadius = radius;
    float error = radius / footprint(r, s.t);
    if (!sorFail && error < s.candidateError) {
        s.candidateT = s.t;
        s.candidateError = error;
    }
    if (!sorFail && error < uHitEps) return 1;
    return (s.t > r.tmax) ? 0 : -1;
}

Trace traceRay(Ray r, float t0, float side, int validate) {
    if (t0 >= r.tmax) return provenEmpty(t0, side);
    float steps = 0.0;
    Enhanced s = Enhanced(uOmega, t0, t0, SDF_FAR, 0.0, 0.0);
    float signedRadius = traceFirst(r, s.t, side, validate, steps);
    s.candidateT = s.t;
    int k = enhancedUpdate(s, r, signedRadius);
    if (k == 1) return Trace(s.t, steps, SDF_TRACE_HIT, side);
    if (k == 0) return Trace(s.t, steps, SDF_TRACE_MISS, side);
    int i = 1;
    if (uMaxSteps > 1) do {
        s.t += s.stepLength;
        signedRadius = side * mapRay(r.ro + s.t * r.rd);
        steps += 1.0;
        ITERS(1);
        k = enhancedUpdate(s, r, signedRadius);
        if (k == 1) return Trace(s.t, steps, SDF_TRACE_HIT, side);
        if (k == 0) return Trace(s.t, steps, SDF_TRACE_MISS, side);
    } while (++i < uMaxSteps && ITERS_LEFT());
    gCapped = gCapped || !ITERS_LEFT();
    // out of steps: the best candidate, if it is within a pixel of a surface
    return Trace(s.candidateT, steps, s.candidateError < 1.0 ? SDF_TRACE_STEP_LIMIT : SDF_TRACE_MISS, side);
}
