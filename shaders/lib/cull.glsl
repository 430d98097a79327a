// Per-region culling (addon/core/culling.py): every slot of the scene (a union member, a
// subtraction's cutter, a repetition's operand) has up to four world boxes after the lights;
// cullMask(region), generated, sets the bit of each slot whose boxes meet the region, and the
// generated map() evaluates a slot only while its bit is in gMask. A region is what the rays
// that use the mask can evaluate: a tile's frustum (primary rays, their normals, materials),
// the cone around a shadow ray, a ball (ambient occlusion). A tile's mask is the same for all
// of its pixels, so a whole SIMD group skips a culled slot, loads of its data included.

#define SLOT_IN(m, i) (((m)[(i) >> 5] & (1u << uint((i) & 31))) != 0u)
#if CULL
uvec4 gMask = uvec4(~0u);          // the slots map() evaluates now
#define SLOT_ON(i) SLOT_IN(gMask, i)
#else
#define SLOT_ON(i) true
#endif
const uvec4 ALL_SLOTS = uvec4(~0u);

// A box is centre (w = 1: an unused box, which meets nothing) and half extents (SDF_FAR: unbounded).
bool emptyBox(vec4 c) { return c.w > 0.5; }

// A frustum as six planes (outward normal, offset) and a margin every box is widened by.
struct Frustum { vec4 p[6]; float margin; };

bool meets(Frustum f, vec4 c, vec4 h) {
    if (emptyBox(c)) return false;
    for (int i = 0; i < 6; i++) {
        if (dot(f.p[i].xyz, c.xyz) + f.p[i].w > dot(abs(f.p[i].xyz), h.xyz) + f.margin) return false;
    }
    return true;
}

// The plane through camera rays a and b, facing away from the point `inside`.
vec4 sidePlane(Ray a, Ray b, vec3 inside) {
    vec3 n = (uOrtho != 0) ? cross(a.rd, b.ro - a.ro) : cross(a.rd, b.rd);
    n /= max(length(n), 1e-30);
    vec4 pl = vec4(n, -dot(n, a.ro));
    return (dot(pl.xyz, inside) + pl.w > 0.0) ? -pl : pl;
}

// The frustum of the full-resolution pixel rectangle lo..hi (pixel units), between the clip planes.
Frustum pixelFrustum(vec2 lo, vec2 hi, float margin) {
    Ray r00 = cameraRay(lo), r10 = cameraRay(vec2(hi.x, lo.y)), r11 = cameraRay(hi), r01 = cameraRay(vec2(lo.x, hi.y));
    Ray rc = cameraRay(0.5 * (lo + hi));
    vec3 inside = rc.ro + rc.rd * max(rc.tmin, 1e-3);
    Frustum f;
    f.p[0] = sidePlane(r00, r10, inside);
    f.p[1] = sidePlane(r10, r11, inside);
    f.p[2] = sidePlane(r11, r01, inside);
    f.p[3] = sidePlane(r01, r00, inside);
    vec3 fwd = normalize(mat3(uCamToWorld) * vec3(0.0, 0.0, -1.0));
    vec3 eye = uCamToWorld[3].xyz;
    f.p[4] = vec4(-fwd, dot(fwd, eye) + uClip.x);          // in front of the near plane
    f.p[5] = vec4(fwd, -dot(fwd, eye) - uClip.y);          // before the far plane
    f.margin = margin;
    return f;
}

// Rays from o along d up to tmax, with everything within m0 + m1 t of the point at t: a shadow
// ray and its penumbra (m1 = 1 / hardness: the light's radius over its distance, a sun's tangent).
struct Cone { vec3 o; vec3 d; vec3 invd; float tmax; float m0; float m1; };

Cone makeCone(vec3 o, vec3 d, float tmax, float m0, float m1) {
    vec3 safe = sign(d + 1e-30) * max(abs(d), vec3(1e-30));
    return Cone(o, d, 1.0 / safe, tmax, m0, m1);
}

bool meets(Cone r, vec4 c, vec4 h) {
    if (emptyBox(c)) return false;
    float tfar = min(r.tmax, length(c.xyz - r.o) + length(h.xyz));
    vec3 hh = h.xyz + (r.m0 + r.m1 * tfar);
    vec3 t0 = (c.xyz - hh - r.o) * r.invd;
    vec3 t1 = (c.xyz + hh - r.o) * r.invd;
    vec3 lo = min(t0, t1), hi = max(t0, t1);
    return max(max(lo.x, lo.y), max(lo.z, 0.0)) <= min(min(hi.x, hi.y), min(hi.z, r.tmax));
}

// Everything within r of c (ambient occlusion's samples along the normal).
struct Ball { vec3 c; float r; };

bool meets(Ball b, vec4 c, vec4 h) {
    if (emptyBox(c)) return false;
    vec3 q = abs(b.c - c.xyz) - h.xyz;
    return length(max(q, 0.0)) <= b.r;
}
