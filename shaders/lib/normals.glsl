// Surface normals from the field, and the field's slope that converts values into distances.

vec3 safeNormalize(vec3 v) {
    float l = length(v);
    return (l > 1e-30) ? v / l : vec3(0.0, 0.0, 1.0);
}

// Four evaluations on a tetrahedron of radius h around p. `slope` receives the field's
// gradient length there (sum e_i f(p + h e_i) = 4/3 h grad f): 1 for an exact field, the
// step factor for a bound, which is what converts field values into distances.
vec3 calcNormal(vec3 p, float h, out float slope) {
    vec3 n = vec3(0.0);
    int i = uZero;             // (uZero: a loop, not four copies of map(); tested at the end of the body)
    do {
        vec3 e = 0.5773502692 * (2.0 * vec3(float(((i + 3) >> 1) & 1), float((i >> 1) & 1), float(i & 1)) - 1.0);
        n += e * mapRay(p + e * h);
    } while (++i < 4);
    slope = length(n) * 0.75 / h;
    return safeNormalize(n);
}
