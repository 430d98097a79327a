// Cone marching through the exact field: the cone around ray r with half angle atan(coneTan)
// (PERSP) or radius coneRadius (ORTHO) holds every ray of a low-resolution texel. A step
// moves the cone's cross-section no further than the empty sphere around the current point
// allows, so for a field that never exceeds the distance no ray of the cone can pass a
// surface before the returned t; it stops where the cone comes within eps full-resolution
// footprints of a surface. `side` is the sign of the field where the cone began: 0 lets
// the first evaluation decide (and returns it).

float coneRadiusAt(float t, float coneTan, float coneRadius) {
    return (uOrtho != 0) ? coneRadius : t * coneTan;
}

float coneMarch(Ray r, float t, inout float side, float coneTan, float coneRadius, float eps, int maxSteps,
                inout float steps, out bool escaped) {
    escaped = true;
    float grow = (uOrtho != 0) ? 0.0 : coneTan;
    int i = 0;
    do {                        // (tested at the end of the body: see trace/sphere.glsl)
        float d = mapRay(r.ro + t * r.rd);
        steps += 1.0;
        if (side == 0.0) side = (d < 0.0) ? -1.0 : 1.0;
        d *= side;
        float gap = d - coneRadiusAt(t, coneTan, coneRadius);
        if (gap < eps * footprint(r, t)) { escaped = false; break; }
        t += gap / (1.0 + grow);
        float far = r.tmax * (1.0 + 2.0 * grow);      // the texel's rays end no later than this
        if (t >= far) { t = far; break; }
        ITERS(1);
    } while (++i < maxSteps && ITERS_LEFT());
    gCapped = gCapped || !ITERS_LEFT();
    return t;
}
