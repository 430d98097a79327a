// The full-resolution pass: for every sample of a pixel, trace the primary ray (from the
// camera or from the head start the method provides), shade it, and accumulate colour,
// the nearest depth and the step counts of the contract.

#include "lib/common.glsl"
#include "lib/sdf.glsl"
#include "generated/map.glsl"
#include "lib/lights.glsl"
#include "lib/normals.glsl"
#include "lib/shadow.glsl"
#include "trace/method.glsl"
#include "start/method.glsl"
#include "lib/shading.glsl"

uniform int uSppSide;          // samples per axis: 1, 2 or 4 (1, 4 or 16 per pixel)
uniform vec2 uSampleCenter;    // where in its cell of the pixel's sample grid a sample lies ((0.5, 0.5): the
                               // centre; progressive refinement renders one sample per pass elsewhere)
uniform float uFilterSide;     // the samples per axis the checker's filter shares the pixel between
#if CULL
uniform usampler2D uCullMask;  // the slots each tile of CULL_TILE x CULL_TILE pixels can reach
#endif
uniform float uHitEpsShade;    // fraction of the footprint used for normals and shadow offsets

layout(location = 0) out vec4 outColor;   // linear rgb, alpha
layout(location = 1) out vec4 outAux;     // depth (SDF_NO_HIT_DEPTH: no hit), primary steps, shadow steps, step-limit samples
layout(location = 2) out vec4 outCounts;  // primitive evaluations (COUNT_PRIMITIVES builds), samples not traced,
                                          // 1 where a loop stopped at the iteration budget (SDF_ITER_BUDGET)

// PROFILE_CUT (addon/eval/profile.py; 0 in every real build) leaves parts of the frame out to time
// them: 1 shading (lights, shadows, sky, fog), 2 normals, 4 materials (map() for mapMat()),
// 8 everything (the pass writes constants: the pipeline's own cost).
#ifndef PROFILE_CUT
#define PROFILE_CUT 0
#endif

void main() {
#if PROFILE_CUT & 8
    outColor = vec4(uWorldColor, 1.0); outAux = vec4(SDF_NO_HIT_DEPTH, 0.0, 0.0, 0.0); outCounts = vec4(0.0);
    return;
#endif
    vec2 pixel = floor(gl_FragCoord.xy);
#if LISTS_TILES
    tileAt(pixel);              // an instanced program's primary rays read this tile's lists
#endif
#if CULL
    gMask = texelFetch(uCullMask, ivec2(pixel) / CULL_TILE, 0);
    loadNodes(gMask);
#else
    loadNodes(ALL_SLOTS);
#endif
    gPixel = pixel;
    vec3 acc = vec3(0.0);
    float zmin = SDF_NO_HIT_DEPTH;
    float primarySteps = 0.0;
    float shadowSteps = 0.0;
    float limited = 0.0;
    float untraced = 0.0;
    // (loops here and below test at the end of their body: see trace/sphere.glsl)
    int sampleIndex = 0;
    do {
            int sx = sampleIndex % uSppSide, sy = sampleIndex / uSppSide;
            vec2 sub = (vec2(float(sx), float(sy)) + uSampleCenter) / float(uSppSide);
            Ray r = cameraRay(pixel + sub);
            Start st = startT(r, pixel);
            Trace tr = traceRay(r, st.t, st.side, VALIDATE_START);
            if (tr.status == SDF_TRACE_HIT) tr.t = projectHit(r, tr.t, tr.side, tr.steps);
            primarySteps += tr.steps;
            if (tr.steps == 0.0) untraced += 1.0;
            if (tr.status == SDF_TRACE_STEP_LIMIT) limited += 1.0;
            vec3 c = uWorldColor;
            if (tr.status != SDF_TRACE_MISS) {
                vec3 p = r.ro + tr.t * r.rd;
                float fp = footprint(r, tr.t);
                float slope;
#if PROFILE_CUT & 2
                vec3 n = -r.rd;
                slope = 1.0;
#else
                vec3 n = calcNormal(p, 0.5 * fp, slope) * tr.side;
#endif
                // what this sample's shading point stands for on the surface: its share of the
                // pixel's footprint, stretched where the surface is seen at a grazing angle
                gFilterWidth = fp / uFilterSide / max(abs(dot(n, r.rd)), 0.05);
                gFilterNormal = n;
#if PROFILE_CUT & 4
                SdfM m = SdfM(map(p), vec4(0.5));
#else
                SdfM m = mapMat(p);
#endif
                if (tr.status == SDF_TRACE_HIT || abs(m.d) < fp) {
                    float eps = uHitEpsShade * fp;
                    // lift the shadow origin clear of the surface in distance, not field, units:
                    // a bound field (slope < 1) would otherwise shadow its own surface
                    slope = clamp(slope, 0.05, 1.0);
                    float lift = (abs(m.d) + 2.0 * eps) / slope;
#if PROFILE_CUT & 1
                    c = m.m.rgb * (0.5 + 0.5 * n.z);
#else
                    c = applyFog(shade(p, n, -r.rd, m.m, eps, lift, slope, shadowSteps), tr.t);
#endif
                    zmin = min(zmin, tr.t * r.zscale);
                }
            }
            acc += c;
    } while (++sampleIndex < uSppSide * uSppSide);
    outColor = vec4(acc / float(uSppSide * uSppSide), 1.0);
    outAux = vec4(zmin, primarySteps, shadowSteps, limited);
#if COUNT_PRIMITIVES
    outCounts = vec4(gPrimEvals, untraced, gCapped ? 1.0 : 0.0, 0.0);
#else
    outCounts = vec4(0.0, untraced, gCapped ? 1.0 : 0.0, 0.0);
#endif
}
