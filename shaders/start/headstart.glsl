// Rays start from the pre-pass. A primary ray starts at its texel's head start (the side
// of the surfaces the texel's ray began on comes along, so a start that lies inside a
// surface is noticed and restarts from the camera). A shadow ray toward one of the first
// PREPASS_SHADOW_LIGHTS lights skips what its texel's low-res shadow ray proved free of
// occluders within reach of its penumbra (lib/prepass_shadow.glsl), when its origin is close
// enough to the low-res one: all of it (the ray is lit) or its first part; it inherits no
// estimate.

#include "lib/lowres.glsl"

uniform sampler2D uHeadStart;
#define DECLARE_SHADOW_START(k) uniform sampler2D uShadowStart##k;
PER_PREPASS_SHADOW_LIGHT(DECLARE_SHADOW_START)

Start startT(Ray r, vec2 pixel) {
    vec4 h = texelFetch(uHeadStart, ivec2(pixel) / uLowFactor, 0);
    return Start(max(h.x, r.tmin), h.z);
}

#if SHADOWS
#if PREPASS_SHADOW_LIGHTS > 0
// The texel's shadow records, read once per shading point before the light loop (shadowsBegin,
// called by shade()): inside the loop the light's index is not a constant, and on llvmpipe a
// chain of `if (light == k) texelFetch(...)` runs every branch, so each light read every
// light's record (36 fetches per sample with six lights, for 6 needed).
vec4 gShadowStarts[PREPASS_SHADOW_LIGHTS];
vec3 gShadowTexelOrigin = vec3(0.0);     // where the texel's shadow rays left from
float gShadowTexelLift = 0.0;
bool gShadowTexelHit = false;            // the texel's ray hit something (its shadow rays exist)

#define SHADOWS_BEGIN() shadowsBegin()
void shadowsBegin() {
    ivec2 texel = ivec2(gPixel) / uLowFactor;
    vec4 head = texelFetch(uHeadStart, texel, 0);
    Ray rc = texelRay(texel);
    gShadowTexelHit = head.y < rc.tmax;
    gShadowTexelOrigin = rc.ro + head.y * rc.rd;
    gShadowTexelLift = head.w;
#define FETCH_SHADOW_START(k) gShadowStarts[k] = texelFetch(uShadowStart##k, texel, 0);
    PER_PREPASS_SHADOW_LIGHT(FETCH_SHADOW_START)
}
#endif

float shadowVisibility(int light, vec3 ro, vec3 rd, float tmin, float tmax, float k, float eps, inout float steps) {
#if PREPASS_SHADOW_LIGHTS > 0
    if (light < PREPASS_SHADOW_LIGHTS && gShadowTexelHit) {
        // how far this ray's points can be from the texel's ray's at the same fraction of the way
        // to the light: at most the distance between their origins (the texel's lifted one)
        float apart = length(ro - gShadowTexelOrigin) + gShadowTexelLift;
        vec4 v = gShadowStarts[light];
        // the texel's ray went deeper than that into an occluder: so does this one, which
        // therefore hits it (sphere tracing cannot step over the inside of a surface)
        if (apart < v.w) return 0.0;
        // against the penumbra cones, twice that toward a light at a finite distance
        float delta = apart * (isSun(light) ? 1.0 : 2.0);
        if (delta <= v.z) {
            // its own first stretch, then nothing within reach of its penumbra up to v.y
            return softShadowSkipping(ro, rd, tmin, tmax, k, eps, uShadowCutoff, v.x, v.y, steps);
        }
    }
#endif
    return softShadowSkipping(ro, rd, tmin, tmax, k, eps, uShadowCutoff, SDF_FAR, SDF_FAR, steps);
}
#endif
