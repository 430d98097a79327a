// Rays start from the pre-pass. A primary ray starts at its texel's head start (the side
// of the surfaces the texel's ray began on comes along, so a start that lies inside a
// surface is noticed and restarts from the camera). A shadow ray toward one of the first
// PREPASS_SHADOW_LIGHTS lights starts where its texel's low-res shadow ray stopped, with
// that ray's penumbra estimate, when its origin is close enough to the low-res origin for
// the skipped part to be free; it needs no tracing at all when the low-res ray reached the
// light.

#include "lib/lowres.glsl"

uniform sampler2D uHeadStart;
#if PREPASS_SHADOW_LIGHTS > 0
uniform sampler2D uShadowStart0;
#endif
#if PREPASS_SHADOW_LIGHTS > 2
uniform sampler2D uShadowStart1;
#endif
#if PREPASS_SHADOW_LIGHTS > 4
uniform sampler2D uShadowStart2;
#endif
#if PREPASS_SHADOW_LIGHTS > 6
uniform sampler2D uShadowStart3;
#endif

struct Start { float t; float side; };

Start startT(Ray r, vec2 pixel) {
    vec4 h = texelFetch(uHeadStart, ivec2(pixel) / uLowFactor, 0);
    return Start(max(h.x, r.tmin), h.z);
}

#if SHADOWS
vec2 shadowStart(int light, ivec2 texel) {
    vec4 v = vec4(0.0);
#if PREPASS_SHADOW_LIGHTS > 0
    if (light < 2) v = texelFetch(uShadowStart0, texel, 0);
#endif
#if PREPASS_SHADOW_LIGHTS > 2
    else if (light < 4) v = texelFetch(uShadowStart1, texel, 0);
#endif
#if PREPASS_SHADOW_LIGHTS > 4
    else if (light < 6) v = texelFetch(uShadowStart2, texel, 0);
#endif
#if PREPASS_SHADOW_LIGHTS > 6
    else v = texelFetch(uShadowStart3, texel, 0);
#endif
    return ((light & 1) == 0) ? v.xy : v.zw;
}

float shadowVisibility(int light, vec3 ro, vec3 rd, float tmin, float tmax, float k, float eps, inout float steps) {
#if PREPASS_SHADOW_LIGHTS > 0
    if (light < PREPASS_SHADOW_LIGHTS) {
        ivec2 texel = ivec2(gPixel) / uLowFactor;
        vec4 head = texelFetch(uHeadStart, texel, 0);
        Ray rc = texelRay(texel);
        if (head.y < rc.tmax) {
            float lowFp = lowFootprint(rc, head.y);
            // distance from this origin to the low-res one, and how it can grow on the way
            float delta = (length(ro - (rc.ro + head.y * rc.rd)) + head.w) * (isSun(light) ? 1.0 : 2.0);
            float early = shadowEarlyEps(lowFp);
            if (delta < early) {
                vec2 v = shadowStart(light, texel);
                if (v.x >= 0.0) {                      // the low-res ray reached the light
                    float res = clamp(v.y, 0.0, 1.0);
                    return (res <= uShadowCutoff) ? 0.0 : res * res * (3.0 - 2.0 * res);
                }
                float t0 = max(tmin, -v.x - delta - early);
                return softShadowFrom(ro, rd, t0, tmax, k, eps, v.y, uShadowCutoff, steps);
            }
        }
    }
#endif
    return softShadowFrom(ro, rd, tmin, tmax, k, eps, 1.0, uShadowCutoff, steps);
}
#endif
