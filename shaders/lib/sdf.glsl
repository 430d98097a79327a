// Signed distance primitives and operators.
//
// Naming (after Inigo Quilez's distance-function article): sdX for primitives,
// opX for operators; the point is always the first argument; domain operators
// return the folded point. Primitives are centred at the origin with Z up (Blender's
// axes); sizes are full extents unless a parameter says radius. Each function states
// whether it is EXACT (the Euclidean distance) or a BOUND (never larger than the
// distance, Lipschitz <= 1 unless noted). The Lipschitz rule: no function scales a
// distance by a fudge factor; a node whose field is steeper than 1 is declared a bound
// in the catalog with its step factor, and the generated map() applies that factor
// explicitly where the node's distance is returned. The numpy twin of every function
// lives in addon/core/kinds/ and is the test oracle.

float dot2(vec2 v) { return dot(v, v); }
float dot2(vec3 v) { return dot(v, v); }
float ndot(vec2 a, vec2 b) { return a.x * b.x - a.y * b.y; }
// A sign that is never 0: on a dividing line the formulas below want "outside", and a shape
// of zero size (everything on its dividing lines) must not turn into a zero field.
float sgn(float x) { return (x < 0.0) ? -1.0 : 1.0; }

// EXACT. Sphere of radius r.
float sdSphere(vec3 p, float r) { return length(p) - r; }

// EXACT. Box with half extents b.
float sdBox(vec3 p, vec3 b) {
    vec3 q = abs(p) - b;
    return length(max(q, 0.0)) + min(max(q.x, max(q.y, q.z)), 0.0);
}

// EXACT. Box with half extents b whose edges are rounded by r (r is clamped to the box).
float sdRoundBox(vec3 p, vec3 b, float r) {
    r = clamp(r, 0.0, min(b.x, min(b.y, b.z)));
    return sdBox(p, b - r) - r;
}

// EXACT. Torus in the XY plane: ring radius R, tube radius r.
float sdTorus(vec3 p, float R, float r) {
    return length(vec2(length(p.xy) - R, p.z)) - r;
}

// EXACT. Capsule along Z, total height h (tip to tip), radius r.
float sdCapsule(vec3 p, float r, float h) {
    float a = max(0.5 * h - r, 0.0);
    p.z -= clamp(p.z, -a, a);
    return length(p) - r;
}

// EXACT. Cylinder along Z, radius r, height h.
float sdCylinder(vec3 p, float r, float h) {
    vec2 d = abs(vec2(length(p.xy), p.z)) - vec2(r, 0.5 * h);
    return min(max(d.x, d.y), 0.0) + length(max(d, 0.0));
}

// EXACT. Capped cone along Z: half height hh, radius r1 at z = -hh, r2 at z = +hh.
float sdCappedCone(vec3 p, float hh, float r1, float r2) {
    vec2 q = vec2(length(p.xy), p.z);
    vec2 k1 = vec2(r2, hh);
    vec2 k2 = vec2(r2 - r1, 2.0 * hh);
    vec2 ca = vec2(q.x - min(q.x, (q.y < 0.0) ? r1 : r2), abs(q.y) - hh);
    vec2 cb = q - k1 + k2 * clamp(dot(k1 - q, k2) / max(dot2(k2), 1e-30), 0.0, 1.0);
    float s = (cb.x < 0.0 && ca.y < 0.0) ? -1.0 : 1.0;
    return s * sqrt(min(dot2(ca), dot2(cb)));
}

// EXACT. Cone along Z, base radius r at z = -h/2, apex at z = +h/2.
float sdCone(vec3 p, float r, float h) { return sdCappedCone(p, 0.5 * h, r, 0.0); }

// EXACT. The plane z = 0, solid below.
float sdPlane(vec3 p) { return p.z; }

// EXACT. The 12 edges of a box with half extents b, bars of half thickness e.
float sdBoxFrame(vec3 p, vec3 b, float e) {
    e = clamp(e, 0.0, min(b.x, min(b.y, b.z)));
    p = abs(p) - b;
    vec3 q = abs(p + e) - e;
    return min(min(
        length(max(vec3(p.x, q.y, q.z), 0.0)) + min(max(p.x, max(q.y, q.z)), 0.0),
        length(max(vec3(q.x, p.y, q.z), 0.0)) + min(max(q.x, max(p.y, q.z)), 0.0)),
        length(max(vec3(q.x, q.y, p.z), 0.0)) + min(max(q.x, max(q.y, p.z)), 0.0));
}

// EXACT. Torus arc in the XY plane, symmetric about +Y, half aperture a (radians).
float sdCappedTorus(vec3 p, float R, float r, float a) {
    vec2 sc = vec2(sin(a), cos(a));
    p.x = abs(p.x);
    float k = (sc.y * p.x > sc.x * p.y) ? dot(p.xy, sc) : length(p.xy);
    return sqrt(max(dot(p, p) + R * R - 2.0 * R * k, 0.0)) - r;
}

// EXACT. Chain link in the XY plane: straight part of length le along Y, ring R, tube r.
float sdLink(vec3 p, float le, float R, float r) {
    vec3 q = vec3(p.x, max(abs(p.y) - 0.5 * le, 0.0), p.z);
    return length(vec2(length(q.xy) - R, q.z)) - r;
}

// EXACT. Two spheres (r1 at z = -h/2, r2 at z = +h/2) joined by their tangent cone.
float sdRoundCone(vec3 p, float h, float r1, float r2) {
    vec2 q = vec2(length(p.xy), p.z + 0.5 * h);
    float b = (r1 - r2) / max(h, 1e-30);
    if (abs(b) >= 1.0) {  // one sphere contains the other
        return (r1 >= r2) ? length(q) - r1 : length(q - vec2(0.0, h)) - r2;
    }
    float a = sqrt(1.0 - b * b);
    float k = dot(q, vec2(-b, a));
    if (k < 0.0) return length(q) - r1;
    if (k > a * h) return length(q - vec2(0.0, h)) - r2;
    return dot(q, vec2(a, b)) - r1;
}

// BOUND. Ellipsoid with semi-axes r. Outside: Quilez's k0*(k0-1)/k1 estimate, exact on the
// surface, below the true distance everywhere, but steeper than 1 near the rim of a thin
// one; inside: the scaled-sphere bound (k0-1)*min(r), Lipschitz 1.
float sdEllipsoid(vec3 p, vec3 r) {
    r = max(r, vec3(1e-6));            // smaller, and length(p / (r * r)) overflows float32
    float k0 = length(p / r);
    if (k0 < 1.0) return (k0 - 1.0) * min(r.x, min(r.y, r.z));
    float k1 = length(p / (r * r));
    return k0 * (k0 - 1.0) / k1;
}

// EXACT. Regular octahedron, centre to vertex s.
float sdOctahedron(vec3 p, float s) {
    p = abs(p);
    float m = p.x + p.y + p.z - s;
    vec3 q;
    if (3.0 * p.x < m) q = p.xyz;
    else if (3.0 * p.y < m) q = p.yzx;
    else if (3.0 * p.z < m) q = p.zxy;
    else return m * 0.57735027;
    float k = clamp(0.5 * (q.z - q.y + s), 0.0, s);
    return length(vec3(q.x, q.y - s + k, q.z - k));
}

// EXACT. Hexagonal prism along Z: apothem (inradius) ra, height h.
float sdHexPrism(vec3 p, float ra, float h) {
    const vec3 k = vec3(-0.8660254038, 0.5, 0.5773502692);
    p = abs(p);
    p.xy -= 2.0 * min(dot(k.xy, p.xy), 0.0) * k.xy;
    vec2 d = vec2(length(p.xy - vec2(clamp(p.x, -k.z * ra, k.z * ra), ra)) * sgn(p.y - ra),
                  p.z - 0.5 * h);
    return min(max(d.x, d.y), 0.0) + length(max(d, 0.0));
}

// EXACT (2D). Equilateral triangle of side 2r centred at its centroid, apex towards +Y.
float sdEquilateralTriangle(vec2 p, float r) {
    const float k = 1.7320508076;
    p.x = abs(p.x) - r;
    p.y = p.y + r / k;
    if (p.x + k * p.y > 0.0) p = vec2(p.x - k * p.y, -k * p.x - p.y) * 0.5;
    p.x -= clamp(p.x, -2.0 * r, 0.0);
    return -length(p) * sgn(p.y);
}

// EXACT. Extrusion of a 2D distance d2 along Z by a height h.
float opExtrude(vec3 p, float d2, float h) {
    vec2 w = vec2(d2, abs(p.z) - 0.5 * h);
    return min(max(w.x, w.y), 0.0) + length(max(w, 0.0));
}

// EXACT. Triangular prism along Z: equilateral cross-section of side s, height h.
float sdTriPrism(vec3 p, float s, float h) {
    return opExtrude(p, sdEquilateralTriangle(p.xy, 0.5 * s), h);
}

// EXACT. Square pyramid: base of side b at z = -h/2, apex at z = +h/2.
float sdPyramid(vec3 p, float b, float h) {
    b = max(b, 1e-12);
    // Quilez's unit-base pyramid (base [-0.5, 0.5]^2 on the ground, apex at height hu),
    // evaluated in units of the base side and scaled back: exact under uniform scale.
    vec3 u = vec3(p.x, p.y, p.z + 0.5 * h) / b;
    float hu = h / b;
    float m2 = hu * hu + 0.25;
    vec2 xy = abs(u.xy);
    xy = (xy.y > xy.x) ? xy.yx : xy;
    xy -= 0.5;
    vec3 q = vec3(xy.y, hu * u.z - 0.5 * xy.x, hu * xy.x + 0.5 * u.z);
    float s = max(-q.x, 0.0);
    float t = clamp((q.y - 0.5 * xy.y) / (m2 + 0.25), 0.0, 1.0);
    float a = m2 * (q.x + s) * (q.x + s) + q.y * q.y;
    float c = m2 * (q.x + 0.5 * t) * (q.x + 0.5 * t) + (q.y - m2 * t) * (q.y - m2 * t);
    float d2 = min(q.y, -q.x * m2 - q.y * 0.5) > 0.0 ? 0.0 : min(a, c);
    return sqrt((d2 + q.z * q.z) / m2) * sgn(max(q.z, -u.z)) * b;
}

// EXACT. Solid angle: the part of a sphere of radius ra inside a cone of half angle a
// around +Z, apex at the origin.
float sdSolidAngle(vec3 p, float a, float ra) {
    vec2 c = vec2(sin(a), cos(a));
    vec2 q = vec2(length(p.xy), p.z);
    float l = length(q) - ra;
    float m = length(q - c * clamp(dot(q, c), 0.0, ra));
    return max(l, m * sgn(c.y * q.x - c.x * q.y));
}

// EXACT. Rhombus in the XY plane with half diagonals la (X) and lb (Y), half thickness
// h along Z, edges rounded by ra.
float sdRhombus(vec3 p, float la, float lb, float h, float ra) {
    p = abs(p);
    vec2 b = vec2(la, lb);
    float f = clamp(ndot(b, b - 2.0 * p.xy) / max(dot(b, b), 1e-30), -1.0, 1.0);
    vec2 q = vec2(length(p.xy - 0.5 * b * vec2(1.0 - f, 1.0 + f))
                      * sgn(p.x * b.y + p.y * b.x - b.x * b.y) - ra,
                  p.z - h);
    return min(max(q.x, q.y), 0.0) + length(max(q, 0.0));
}

// EXACT. Sphere of radius r cut by the plane z = c (the part below is kept).
float sdCutSphere(vec3 p, float r, float c) {
    c = clamp(c, -r, r);
    float w = sqrt(max(r * r - c * c, 0.0));
    vec2 q = vec2(length(p.xy), p.z);
    float s = max((c - r) * q.x * q.x + w * w * (c + r - 2.0 * q.y), c * q.x - w * q.y);
    return (s < 0.0) ? length(q) - r : (q.x < w) ? c - q.y : length(q - vec2(w, c));
}

// EXACT. Shell of a sphere (radius r, wall thickness t) cut by the plane z = c.
float sdCutHollowSphere(vec3 p, float r, float c, float t) {
    c = clamp(c, -r, r);
    float w = sqrt(max(r * r - c * c, 0.0));
    vec2 q = vec2(length(p.xy), p.z);
    return ((c * q.x < w * q.y) ? length(q - vec2(w, c)) : abs(length(q) - r)) - 0.5 * t;
}

// ---- combination operators (BOUND when smooth: Lipschitz 1, below the true distance)

float opUnion(float a, float b) { return min(a, b); }
float opSubtraction(float a, float b) { return max(a, -b); }   // a minus b
float opIntersection(float a, float b) { return max(a, b); }

// Quadratic polynomial smooth minimum; k is the blend radius in metres.
float opSmoothUnion(float a, float b, float k) {
    k = max(k, 1e-12);
    float h = max(k - abs(a - b), 0.0) / k;
    return min(a, b) - h * h * k * 0.25;
}
float opSmoothSubtraction(float a, float b, float k) { return -opSmoothUnion(-a, b, k); }
float opSmoothIntersection(float a, float b, float k) { return -opSmoothUnion(-a, -b, k); }

// Distance plus surface colour (rgb) and roughness (a), for the shading evaluation.
struct SdfM { float d; vec4 m; };

SdfM opUnionM(SdfM a, SdfM b) { return (b.d < a.d) ? b : a; }
SdfM opSubtractionM(SdfM a, SdfM b) { return (-b.d > a.d) ? SdfM(-b.d, b.m) : a; }
SdfM opIntersectionM(SdfM a, SdfM b) { return (b.d > a.d) ? b : a; }
// Smooth forms blend the materials with the same weight that blends the distances.
SdfM opSmoothUnionM(SdfM a, SdfM b, float k) {
    float w = clamp(0.5 + 0.5 * (a.d - b.d) / max(k, 1e-12), 0.0, 1.0);
    return SdfM(opSmoothUnion(a.d, b.d, k), mix(a.m, b.m, w));
}
SdfM opSmoothSubtractionM(SdfM a, SdfM b, float k) {
    float w = clamp(0.5 + 0.5 * (-b.d - a.d) / max(k, 1e-12), 0.0, 1.0);
    return SdfM(opSmoothSubtraction(a.d, b.d, k), mix(a.m, b.m, w));
}
SdfM opSmoothIntersectionM(SdfM a, SdfM b, float k) {
    float w = clamp(0.5 + 0.5 * (b.d - a.d) / max(k, 1e-12), 0.0, 1.0);
    return SdfM(opSmoothIntersection(a.d, b.d, k), mix(a.m, b.m, w));
}

// ---- domain operators: map a point into the operand's space

// Repetition: opRepeatCell in lib/repeat.glsl.

// Mirror across the planes x = 0, y = 0, z = 0 where axes is 1. Exact for an operand on
// the positive side.
vec3 opMirror(vec3 p, vec3 axes) { return mix(p, abs(p), axes); }

// n copies around Z, the operand placed along +X. Exact while it stays in its sector.
vec3 opPolarRepeat(vec3 p, float n) {
    n = max(n, 1.0);
    float sector = 6.283185307 / n;
    float a = atan(p.y, p.x) + 0.5 * sector;
    a = a - sector * floor(a / sector) - 0.5 * sector;
    return vec3(length(p.xy) * vec2(cos(a), sin(a)), p.z);
}

// EXACT for an exact operand. Stretches the operand by full lengths e along each axis.
vec3 opElongate(vec3 p, vec3 e) { return p - clamp(p, -0.5 * e, 0.5 * e); }

// BOUND. Twist around Z by `rate` radians per metre (Lipschitz sqrt(1 + (rate r)^2) at
// distance r from the axis: the catalog derives the step factor from the operand's bound).
vec3 opTwist(vec3 p, float rate) {
    float a = rate * p.z;
    float c = cos(a), s = sin(a);
    return vec3(c * p.x - s * p.y, s * p.x + c * p.y, p.z);
}

// A warp's step factor holds only inside the cylinder its operands fill (axis Z, radius
// b.x, z in [b.y, b.z], grown by the margin b.w): outside it, the distance to the cylinder
// plus the margin, which never exceeds the distance to the operands.
float opWarpBound(float d, vec3 p, vec4 b) {
    vec2 w = vec2(length(p.xy) - b.x, abs(p.z - 0.5 * (b.y + b.z)) - 0.5 * (b.z - b.y));
    float outside = min(max(w.x, w.y), 0.0) + length(max(w, 0.0));
    return (outside > 0.0) ? outside + b.w : max(d, outside);
}

// BOUND. Bend the X axis towards +Z by `rate` radians per metre (Lipschitz 1 + rate r at
// distance r from the Y axis: step factor from the operand's bound, as for twist).
vec3 opBend(vec3 p, float rate) {
    float a = rate * p.x;
    float c = cos(a), s = sin(a);
    return vec3(c * p.x + s * p.z, p.y, -s * p.x + c * p.z);
}

// ---- distance modifiers

// EXACT for an exact convex operand. Grows the surface by r.
float opRound(float d, float r) { return d - r; }
// EXACT. A shell of thickness t around the surface.
float opOnion(float d, float t) { return abs(d) - 0.5 * t; }

// BOUND (step factor from the catalog). Vertical grooves around Z: the surface moves in
// by depth * (0.5 + 0.5 sin(count * angle)), fading to nothing towards the axis inside
// `radius` so that the slope stays bounded.
float opFlutes(float d, vec3 p, float count, float depth, float radius) {
    float rho = length(p.xy);
    float a = atan(p.y, p.x);
    return d + depth * min(1.0, rho / max(radius, 1e-12)) * (0.5 + 0.5 * sin(count * a));
}
