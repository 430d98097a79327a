// The low-resolution pre-pass of the Skipping Spheres method: one ray per texel of
// 1/uLowFactor of the resolution per axis, through the texel's centre.
//
// HEAD_START_MODE SDF_HEAD_START_PAPER: trace mapPre(), where every primitive is inflated about
// its own origin (deflated where the camera is inside it, the other way round for
// subtracted shapes), and stop early, at uEarlyEps scene units (or uEarlyEpsFootprint
// low-resolution footprints) from a surface. SDF_HEAD_START_CONSERVATIVE: march a
// cone that holds every full-resolution ray of the texel through the exact field, and
// stop where it touches a surface: for a field that never exceeds the distance, no ray of
// the texel can pass a surface before the head start.
//
// With PREPASS_SHADOW_LIGHTS > 0, the ray then converges onto the surface and traces a
// shadow ray toward each of the first lights, and leaves the full pass the stretch of it that
// no occluder comes near (lib/prepass_shadow.glsl).

#include "lib/common.glsl"
#include "lib/sdf.glsl"
#include "generated/map.glsl"
#include "lib/lights.glsl"
#include "lib/normals.glsl"
#include "lib/lowres.glsl"
#include "lib/cone.glsl"
#include "lib/prepass_shadow.glsl"

uniform int uPreMaxSteps;
uniform float uEarlyEps;            // scene units
uniform float uEarlyEpsFootprint;   // > 0: early termination at this many low-res footprints instead
uniform float uConeTan;             // PERSP: tangent of the cone's half angle
uniform float uConeRadius;          // ORTHO: the cylinder's radius (metres)
uniform float uConeEps;             // stop when the cone is this many full-res footprints from a surface
uniform float uHitEps;              // the full pass's threshold (used when early termination is off)

layout(location = 0) out vec4 outHead;    // head start t, converged t (shadows), side, shadow-origin lift
layout(location = 1) out vec4 outSteps;   // primary evaluations, shadow evaluations, primitive evaluations
// (written out: a location must be a literal in GLSL 4.10, which PER_PREPASS_SHADOW_LIGHT cannot give)
#if PREPASS_SHADOW_LIGHTS > 0
layout(location = 2) out vec4 outShadow0;
#endif
#if PREPASS_SHADOW_LIGHTS > 1
layout(location = 3) out vec4 outShadow1;
#endif
#if PREPASS_SHADOW_LIGHTS > 2
layout(location = 4) out vec4 outShadow2;
#endif
#if PREPASS_SHADOW_LIGHTS > 3
layout(location = 5) out vec4 outShadow3;
#endif
#if PREPASS_SHADOW_LIGHTS > 4
layout(location = 6) out vec4 outShadow4;
#endif
#if PREPASS_SHADOW_LIGHTS > 5
layout(location = 7) out vec4 outShadow5;
#endif

// a texel whose inflated ray escaped gives its pixels this fraction of the far distance as their head
// start (not a proof that nothing is there: the full pass looks over the last tenth)
#define ESCAPED_HEAD_START 0.9
// the evaluations counted for a converged texel's shadow origin: calcNormal's four and the residual's one
#define NORMAL_AND_RESIDUAL_EVALS 5.0

void main() {
    vec2 texel = floor(gl_FragCoord.xy);
#if LISTS_TILES
    tileAt(texel * float(uLowFactor));     // the texel's pixels all lie in this tile (a multiple of the texel)
#endif
#if CULL
    gMask = cullMask(pixelFrustum(texel * float(uLowFactor) - 1.0, (texel + 1.0) * float(uLowFactor) + 1.0, 0.0));
    loadNodes(gMask);
#else
    loadNodes(ALL_SLOTS);
#endif
    Ray r = cameraRay((texel + 0.5) * float(uLowFactor));
    float t = r.tmin;
    float side = 1.0;
    float steps = 0.0;
    bool escaped = true;
#if HEAD_START_MODE == SDF_HEAD_START_PAPER
    int i = 0;
    side = 0.0;
    do {                        // (tested at the end of the body: see trace/sphere.glsl)
        float d = mapPre(r.ro + t * r.rd);
        steps += 1.0;
        if (side == 0.0) side = (d < 0.0) ? -1.0 : 1.0;
        d *= side;
        float eps = (EARLY_TERMINATION == 0) ? uHitEps * footprint(r, t)
                  : (uEarlyEpsFootprint > 0.0) ? uEarlyEpsFootprint * lowFootprint(r, t) : uEarlyEps;
        if (d < eps) { escaped = false; break; }
        t += d;
        if (t >= r.tmax) { t = ESCAPED_HEAD_START * r.tmax; break; }     // not a proof: let the full pass look
        ITERS(1);
    } while (++i < uPreMaxSteps && ITERS_LEFT());
    gCapped = gCapped || !ITERS_LEFT();
#else
    side = 0.0;
    t = coneMarch(r, t, side, uConeTan, uConeRadius, uConeEps, uPreMaxSteps, steps, escaped);
#endif
    float head = t;
    float tsurf = r.tmax;
    float liftOut = 0.0;
    float shadowSteps = 0.0;
#if PREPASS_SHADOW_LIGHTS > 0
    vec4 sh[SDF_MAX_PREPASS_SHADOW_LIGHTS];
    for (int i = 0; i < SDF_MAX_PREPASS_SHADOW_LIGHTS; i++) sh[i] = vec4(0.0, 0.0, -1.0, 0.0);   // nothing to reuse
    if (!escaped) {
        tsurf = convergeLow(r, head, side, steps);
        vec3 p = r.ro + tsurf * r.rd;
        float lowFp = lowFootprint(r, tsurf);
        float slope;
        vec3 n = calcNormal(p, 0.5 * lowFp, slope) * side;
        slope = clamp(slope, 0.05, 1.0);
        float eps = 0.05 * lowFp;
        float lift = (abs(map(p)) + 2.0 * eps) / slope;
        steps += NORMAL_AND_RESIDUAL_EVALS;
        vec3 o = p + n * lift;
        liftOut = lift;
        int i = 0;
        do {
            sh[i] = prepassShadow(i, o, n, lift, shadowReuseClearance(lowFp), shadowSteps);
        } while (++i < PREPASS_SHADOW_LIGHTS);
    }
#define WRITE_SHADOW(k) outShadow##k = sh[k];
    PER_PREPASS_SHADOW_LIGHT(WRITE_SHADOW)
#endif
    outHead = vec4(head, tsurf, side, liftOut);
#if COUNT_PRIMITIVES
    outSteps = vec4(steps, shadowSteps, gPrimEvals, gCapped ? 1.0 : 0.0);
#else
    outSteps = vec4(steps, shadowSteps, 0.0, gCapped ? 1.0 : 0.0);
#endif
}
