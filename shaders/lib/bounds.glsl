// Bounding volumes in map(): every node's block ends with its axis-aligned bound (centre,
// half extents) in the frame its parent evaluates it in. A subtree of a union is skipped
// while the distance to its bound exceeds the best distance found so far, and the bound's
// distance stands in for it; a cutter of a subtraction is skipped while its bound is
// farther than the cut already is deep. Both leave the field a correct bound.

float boundDistanceRows(vec3 p, vec4 c, vec4 h) {
    vec3 q = abs(p - c.xyz) - h.xyz;
    return length(max(q, 0.0)) + min(max(q.x, max(q.y, q.z)), 0.0);
}

float boundDistance(vec3 p, int texel) { return boundDistanceRows(p, D(texel), D(texel + 1)); }

#if COUNT_PRIMITIVES
float gPrimEvals = 0.0;
#define PRIM_COUNT() (gPrimEvals += 1.0)
#else
#define PRIM_COUNT() 0.0
#endif
