// Sphere tracing (Hart 1996), the ground truth: step by the distance until it falls below a fraction
// uHitEps of the pixel footprint. The sign of the first evaluation decides the side, so
// a ray that starts inside a solid marches to the inner surface.

uniform float uHitEps;     // hit threshold, fraction of the pixel footprint
uniform int uMaxSteps;

Trace traceRay(Ray r, float t0) {
    float t = t0;
    float side = 1.0;
    float steps = 0.0;
    for (int i = 0; i < uMaxSteps; i++) {
        float d = map(r.ro + t * r.rd);
        steps += 1.0;
        if (i == 0) side = (d < 0.0) ? -1.0 : 1.0;
        d *= side;
        if (d < uHitEps * footprint(r, t)) return Trace(t, steps, 1, side);
        t += d;
        if (t > r.tmax) return Trace(t, steps, 0, side);
    }
    return Trace(t, steps, 2, side);
}

float shadowVisibility(vec3 ro, vec3 rd, float tmin, float tmax, float k, float eps, inout float steps) {
    return softShadow(ro, rd, tmin, tmax, k, eps, steps);
}
