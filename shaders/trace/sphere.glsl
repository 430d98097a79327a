// Sphere tracing (Hart 1996): step by the distance until it falls below a fraction
// uHitEps of the pixel footprint. `side` is the sign of the field where the ray began
// (-1 inside a solid: the ray then marches to the inner surface); 0 lets the first
// evaluation decide. With a head start (validate != 0), a start on the wrong side of a
// surface means the head start passed it: the ray restarts from the camera instead of
// reporting the surface behind it. uProjectHits extra evaluations move a hit onto the
// surface, so that loose thresholds still shade consistently.

uniform float uHitEps;     // hit threshold, fraction of the pixel footprint
uniform int uMaxSteps;
uniform int uProjectHits;

Trace traceRay(Ray r, float t0, float side, int validate) {
    if (t0 >= r.tmax) return Trace(t0, 0.0, 0, (side == 0.0) ? 1.0 : side);   // proven empty
    if (t0 <= r.tmin) side = 0.0;     // a ray that starts at the camera finds its own side
    float t = t0;
    float steps = 0.0;
    for (int i = 0; i < uMaxSteps; i++) {
        float d = map(r.ro + t * r.rd);
        steps += 1.0;
        if (i == 0) {
            if (side == 0.0) {
                side = (d < 0.0) ? -1.0 : 1.0;
            } else if (validate != 0 && d * side < 0.0 && t > r.tmin) {
                t = r.tmin;                         // started inside: trace from the camera
                side = 0.0;
                i = -1;
                continue;
            }
        }
        d *= side;
        if (d < uHitEps * footprint(r, t)) {
            for (int j = 0; j < uProjectHits; j++) {
                t += side * map(r.ro + t * r.rd);
                steps += 1.0;
            }
            return Trace(t, steps, 1, side);
        }
        t += d;
        if (t > r.tmax) return Trace(t, steps, 0, side);
    }
    return Trace(t, steps, 2, side);
}
