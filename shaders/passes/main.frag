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
uniform float uHitEpsShade;    // fraction of the footprint used for normals and shadow offsets

layout(location = 0) out vec4 outColor;   // linear rgb, alpha
layout(location = 1) out vec4 outAux;     // depth (1e10: no hit), primary steps, shadow steps, step-limit samples
layout(location = 2) out vec4 outCounts;  // primitive evaluations (COUNT_PRIMITIVES builds), samples not traced

void main() {
    loadNodes();
    vec2 pixel = floor(gl_FragCoord.xy);
    gPixel = pixel;
    vec3 acc = vec3(0.0);
    float zmin = 1e10;
    float primarySteps = 0.0;
    float shadowSteps = 0.0;
    float limited = 0.0;
    float untraced = 0.0;
    for (int sy = 0; sy < uSppSide; sy++) {
        for (int sx = 0; sx < uSppSide; sx++) {
            vec2 sub = (vec2(float(sx), float(sy)) + 0.5) / float(uSppSide);
            Ray r = cameraRay(pixel + sub);
            Start st = startT(r, pixel);
            Trace tr = traceRay(r, st.t, st.side, VALIDATE_START);
            primarySteps += tr.steps;
            if (tr.steps == 0.0) untraced += 1.0;
            if (tr.status == 2) limited += 1.0;
            vec3 c = uWorldColor;
            if (tr.status != 0) {
                vec3 p = r.ro + tr.t * r.rd;
                float fp = footprint(r, tr.t);
                SdfM m = mapMat(p);
                if (tr.status == 1 || abs(m.d) < fp) {
                    float slope;
                    vec3 n = calcNormal(p, 0.5 * fp, slope) * tr.side;
                    float eps = uHitEpsShade * fp;
                    // lift the shadow origin clear of the surface in distance, not field, units:
                    // a bound field (slope < 1) would otherwise shadow its own surface
                    slope = clamp(slope, 0.05, 1.0);
                    float lift = (abs(m.d) + 2.0 * eps) / slope;
                    c = applyFog(shade(p, n, -r.rd, m.m, eps, lift, slope, shadowSteps), tr.t);
                    zmin = min(zmin, tr.t * r.zscale);
                }
            }
            acc += c;
        }
    }
    outColor = vec4(acc / float(uSppSide * uSppSide), 1.0);
    outAux = vec4(zmin, primarySteps, shadowSteps, limited);
#if COUNT_PRIMITIVES
    outCounts = vec4(gPrimEvals, untraced, 0.0, 0.0);
#else
    outCounts = vec4(0.0, untraced, 0.0, 0.0);
#endif
}
