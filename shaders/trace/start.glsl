// The first evaluation of a primary trace, shared by every tracing loop so that none of them
// handles its start inside the loop (a loop that restarts itself, `i = -1; continue`, ran 3x
// slower on llvmpipe for the same steps). `side` is the sign of the field where the ray
// began (-1 inside a solid: the ray then marches to the inner surface); 0 lets the first
// evaluation decide. With a head start (validate != 0), a start on the wrong side of a
// surface means the head start passed it: the ray restarts from the camera instead of
// reporting the surface behind it. Returns the signed-corrected field at t (>= 0 outside).
// With it, what every loop starts with: its uniforms, the trace of a start at or past the far
// end, and (sphere, relaxed) the hit test.

uniform float uHitEps;     // hit threshold, fraction of the pixel footprint
uniform int uMaxSteps;

// A start at or past the far end was proven empty: a miss, with no evaluation.
Trace provenEmpty(float t0, float side) { return Trace(t0, 0.0, SDF_TRACE_MISS, (side == 0.0) ? 1.0 : side); }

// The distance d at t is within a fraction uHitEps of the pixel footprint: a hit.
bool hitAt(Ray r, float t, float d) { return d < uHitEps * footprint(r, t); }

float traceFirst(Ray r, inout float t, inout float side, int validate, inout float steps) {
    if (t <= r.tmin) side = 0.0;     // a ray that starts at the camera finds its own side
    float d = mapRay(r.ro + t * r.rd);
    steps += 1.0;
    if (side != 0.0 && validate != 0 && d * side < 0.0) {
        t = r.tmin;                   // started inside: trace from the camera
        d = mapRay(r.ro + t * r.rd);
        steps += 1.0;
        side = 0.0;
    }
    if (side == 0.0) side = (d < 0.0) ? -1.0 : 1.0;
    return d * side;
}

// PROJECT_HITS extra evaluations move a hit onto the surface, so that loose thresholds still
// shade consistently (main.frag applies it once, after whichever tracer ran).
float projectHit(Ray r, float t, float side, inout float steps) {
#if PROJECT_HITS > 0
    int j = 0;
    do {
        t += side * mapRay(r.ro + t * r.rd);
        steps += 1.0;
    } while (++j < PROJECT_HITS);
#endif
    return t;
}
