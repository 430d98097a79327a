// Auto-relaxed sphere tracing (Ban & Valasek 2023): the slope m of the field along the
// ray is estimated from the accepted steps (exponential average, weight uRelaxB), and the
// next step is omega * d with omega = 2 / (1 - m), the largest step whose unbounding
// sphere still overlaps the current one on a surface of that slope; omega is capped at
// uOmegaMax. A step whose spheres do not overlap is rejected: the ray stays, forgets the
// slope and takes a plain sphere-tracing step. So no surface can lie in a skipped gap,
// and the hit test is sphere tracing's (a fraction uHitEps of the pixel footprint).
// `side` and `validate` work as in trace/sphere.glsl.

uniform float uHitEps;
uniform int uMaxSteps;
uniform int uProjectHits;
uniform float uRelaxB;
uniform float uOmegaMax;

Trace traceRay(Ray r, float t0, float side, int validate) {
    if (t0 >= r.tmax) return Trace(t0, 0.0, 0, (side == 0.0) ? 1.0 : side);   // proven empty
    if (t0 <= r.tmin) side = 0.0;     // a ray that starts at the camera finds its own side
    float t = t0;
    float steps = 1.0;
    float d = map(r.ro + t * r.rd);
    if (side == 0.0) {
        side = (d < 0.0) ? -1.0 : 1.0;
    } else if (validate != 0 && d * side < 0.0 && t > r.tmin) {
        t = r.tmin;                                   // started inside: trace from the camera
        d = map(r.ro + t * r.rd);
        steps += 1.0;
        side = (d < 0.0) ? -1.0 : 1.0;
    }
    d *= side;
    float m = -1.0;
    float z = d;
    for (int i = 1; i < uMaxSteps; i++) {
        if (d < uHitEps * footprint(r, t)) {
            for (int j = 0; j < uProjectHits; j++) {
                t += side * map(r.ro + t * r.rd);
                steps += 1.0;
            }
            return Trace(t, steps, 1, side);
        }
        if (t + d > r.tmax) return Trace(t + d, steps, 0, side);
        float T = t + z;
        float D = side * map(r.ro + T * r.rd);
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
    }
    return Trace(t, steps, 2, side);
}
