// A custom SDF node's code: a ball of gyroid lattice.
// The parameters after p are the node's values, shown in the panel under these names; the comment
// after each is its default. The add-on's own library (shaders/lib/sdf.glsl: sdSphere, sdBox,
// opSmoothUnion, ...) can be called here too.
//
// The node asks for the function's Lipschitz bound (its steepest slope; 1 by default). The gyroid
// g = sin(x)cos(y) + sin(y)cos(z) + sin(z)cos(x) at `scale` has a slope of at most sqrt(6) * scale
// (each partial derivative is at most sqrt(2) * scale), so dividing by that keeps it 1 and the
// node's default stays safe. (Without the division, set the node's Lipschitz to sqrt(6) * scale.)

float sdf(vec3 p, float radius /* 0.8 */, float scale /* 8.0 */, float thickness /* 0.3 */)
{
    vec3 q = p * scale;
    float g = dot(sin(q), cos(q.yzx));
    float lattice = (abs(g) - thickness) / (2.4494897 * scale);
    return max(length(p) - radius, lattice);
}
