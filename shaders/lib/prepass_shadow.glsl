// Shadow rays of the pre-pass. A light's result is (t_from, t_to, clearance, depth): between t_from and
// t_to the texel's shadow ray kept every occluder clear of its penumbra cone, widened by
// `clearance` metres (t_to is the light's distance if it reached the light so). Before t_from it
// was still leaving its own surface. A full-resolution shadow ray whose origin lies within
// `clearance` of the texel's (start/headstart.glsl) traces its own first stretch, as its own
// surface is its own, skips from t_from to t_to, where no occluder is within reach of its
// penumbra, and is lit from there if t_to is the light's distance, else traces on. The fourth
// value is how deep the texel's ray went into the occluder it met: a full ray whose points are
// all closer than that to the texel's ray's passes inside the occluder too, so it is dark, as
// its own trace would find. It inherits no estimate, so no pixel takes a penumbra its own
// geometry would not give.

// Sphere-trace the exact field from the head start to a quarter of the low-res footprint:
// the surface point the texel's shadow rays leave from (in at most CONVERGE_LOW_MAX_STEPS: the head
// start is within a few low-res footprints of it).
#define CONVERGE_LOW_MAX_STEPS 64
float convergeLow(Ray r, float t, float side, inout float steps) {
    int i = 0;
    do {                        // (tested at the end of the body: see trace/sphere.glsl)
        float d = side * mapRay(r.ro + t * r.rd);
        steps += 1.0;
        if (d < 0.25 * float(uLowFactor) * footprint(r, t) || t >= r.tmax) break;
        t += d;
        ITERS(1);
    } while (++i < CONVERGE_LOW_MAX_STEPS && ITERS_LEFT());
    return min(t, r.tmax);
}

#if PREPASS_SHADOW_LIGHTS > 0
vec4 prepassShadowTrace(LightSample s, vec3 o, float lift, float target, inout float steps);

// Toward light `light` from o (lifted off the surface with normal n by `lift`): where the
// clearance holds `target` (what the texel's pixels' origins can be away from o).
vec4 prepassShadow(int light, vec3 o, vec3 n, float lift, float target, inout float steps) {
    LightSample s = lightSample(light, o);
    // facing away here says nothing about the texel's other pixels: let them trace
    if (!s.shadows || dot(n, s.L) <= 0.0 || max(s.E.r, max(s.E.g, s.E.b)) <= 0.0) return vec4(0.0, 0.0, -1.0, 0.0);
#if CULL
    uvec4 texelMask = gMask;
    gMask = cullMask(makeCone(o, s.L, s.dist, target, penumbraCone(s.k)));
    loadNodes(gMask);
#endif
    vec4 v = prepassShadowTrace(s, o, lift, target, steps);
#if CULL
    gMask = texelMask;
#endif
    return v;
}

vec4 prepassShadowTrace(LightSample s, vec3 o, float lift, float target, inout float steps) {
    float cone = penumbraCone(s.k);
    float t = lift;
    float h = map(o + s.L * t);
    steps += 1.0;
    float from = -1.0;              // where the stretch clear of everything began (-1: not yet)
    float to = 0.0;                 // and where it ended
    float clearance = -1.0;
    bool occluded = false;
    bool ended = false;             // the first clear stretch ended: trace on for an occluder
    int i = 0;
    do {                            // (tested at the end of the body: see trace/sphere.glsl)
        if (h < 0.05 * target) { occluded = true; break; }  // an occluder: the full rays trace it
        float next = min(t + h, s.dist);
        float hn = (next < s.dist) ? map(o + s.L * next) : h;
        steps += (next < s.dist) ? 1.0 : 0.0;
        // between two samples the field is at least half the smaller one (each bounds it there):
        // the clearance of the whole step, against the cone at its far end
        float c = 0.5 * min(h, hn) - cone * next;
        if (!ended) {
            if (c >= target) {
                if (from < 0.0) { from = t; clearance = c; }
                clearance = min(clearance, c);
                to = next;
            } else if (from >= 0.0) {
                ended = true;
            }
        }
        t = next;
        h = hn;
        ITERS(1);
    } while (t < s.dist && ++i < uShadowMaxSteps && ITERS_LEFT());
    gCapped = gCapped || !ITERS_LEFT();
    // Past the occluder's surface: how deep the ray goes into it within a few steps. A full ray
    // whose points are each less than that from this ray's passes inside it too, so it is in
    // the occluder's shadow whatever its own estimate would have been before (it returns 0).
    float depth = 0.0;
    if (occluded) {
        float ti = t;
        int j = 0;
        do {
            ti += max(-h, target);
            if (ti >= s.dist) break;
            h = map(o + s.L * ti);
            steps += 1.0;
            depth = max(depth, -h);
        } while (depth < 4.0 * target && ++j < 4);
    }
    return (from >= 0.0) ? vec4(from, to, clearance, depth) : vec4(0.0, 0.0, -1.0, depth);
}
#endif
