// Enhanced sphere tracing (Keinert et al. 2014): over-relaxed steps omega * d; when two
// consecutive unbounding spheres do not overlap (|d_prev| + |d| < step) the step was too
// long: go back and continue with omega = 1. Termination on the screen-space error, the
// distance against the pixel footprint (uHitEps of it); the candidate with the smallest
// error is kept, so a ray that runs out of steps still reports its best point. The sign of
// the field where the ray starts decides the side, so rays that start inside work.

uniform float uHitEps;
uniform int uMaxSteps;
uniform int uProjectHits;
uniform float uOmega;

Trace traceRay(Ray r, float t0, float side, int validate) {
    if (t0 >= r.tmax) return Trace(t0, 0.0, 0, (side == 0.0) ? 1.0 : side);   // proven empty
    if (t0 <= r.tmin) side = 0.0;     // a ray that starts at the camera finds its own side
    float omega = uOmega;
    float t = t0;
    float steps = 0.0;
    float candidateT = t0;
    float candidateError = 1e30;
    float previousRadius = 0.0;
    float stepLength = 0.0;
    for (int i = 0; i < uMaxSteps; i++) {
        float d = map(r.ro + t * r.rd);
        steps += 1.0;
        if (i == 0) {
            if (side == 0.0) {
                side = (d < 0.0) ? -1.0 : 1.0;
            } else if (validate != 0 && d * side < 0.0 && t > r.tmin) {
                t = r.tmin;
                side = 0.0;
                i = -1;
                continue;
            }
        }
        float signedRadius = side * d;
        float radius = abs(signedRadius);
        bool sorFail = omega > 1.0 && (radius + previousRadius) < stepLength;
        if (sorFail) {
            stepLength -= omega * stepLength;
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
        if (!sorFail && error < uHitEps) {
            for (int j = 0; j < uProjectHits; j++) {
                t += side * map(r.ro + t * r.rd);
                steps += 1.0;
            }
            return Trace(t, steps, 1, side);
        }
        if (t > r.tmax) return Trace(t, steps, 0, side);
        t += stepLength;
    }
    // out of steps: the best candidate, if it is within a pixel of a surface
    return Trace(candidateT, steps, candidateError < 1.0 ? 2 : 0, side);
}
