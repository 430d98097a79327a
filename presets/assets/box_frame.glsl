// A custom SDF node's code: the edges of a box (Inigo Quilez's exact box frame distance).
// The parameters after p are the node's values, shown in the panel under these names; the comment
// after each is its default.
// It is an exact distance, so its Lipschitz bound is 1 (the node's default).

float sdf(vec3 p, vec3 size /* 0.8 0.6 0.5 */, float thickness /* 0.06 */)
{
    p = abs(p) - size;
    vec3 q = abs(p + thickness) - thickness;
    return min(min(
        length(max(vec3(p.x, q.y, q.z), 0.0)) + min(max(p.x, max(q.y, q.z)), 0.0),
        length(max(vec3(q.x, p.y, q.z), 0.0)) + min(max(q.x, max(p.y, q.z)), 0.0)),
        length(max(vec3(q.x, q.y, p.z), 0.0)) + min(max(q.x, max(q.y, p.z)), 0.0));
}
