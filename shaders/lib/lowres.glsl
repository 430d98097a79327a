// What the pre-pass and the full pass that reads it agree on about the low-res buffer.

uniform int uLowFactor;            // texels are uLowFactor x uLowFactor full-resolution pixels

// PER_PREPASS_SHADOW_LIGHT(X) is X(0) X(1) ... X(PREPASS_SHADOW_LIGHTS - 1): the lines written once per
// light of the pre-pass's shadows, each of which names its own sampler or output (a name cannot be
// indexed), up to SDF_MAX_PREPASS_SHADOW_LIGHTS (6).
#define SHADOW_LIGHTS_0(X)
#define SHADOW_LIGHTS_1(X) X(0)
#define SHADOW_LIGHTS_2(X) SHADOW_LIGHTS_1(X) X(1)
#define SHADOW_LIGHTS_3(X) SHADOW_LIGHTS_2(X) X(2)
#define SHADOW_LIGHTS_4(X) SHADOW_LIGHTS_3(X) X(3)
#define SHADOW_LIGHTS_5(X) SHADOW_LIGHTS_4(X) X(4)
#define SHADOW_LIGHTS_6(X) SHADOW_LIGHTS_5(X) X(5)
#define SHADOW_LIGHTS_N(n, X) SHADOW_LIGHTS_##n(X)          // (one level more: n is expanded first)
#define PER_PREPASS_SHADOW_LIGHT(X) SHADOW_LIGHTS_N(PREPASS_SHADOW_LIGHTS, X)

float lowFootprint(Ray r, float t) { return float(uLowFactor) * footprint(r, t); }

// The texel's ray, through its centre.
Ray texelRay(ivec2 texel) { return cameraRay((vec2(texel) + 0.5) * float(uLowFactor)); }

// The clearance a low-res shadow ray keeps for its texel's pixels: their shadow rays leave from
// within about a low-res footprint of its origin (two, with the lifts), so one that kept
// occluders this far outside its penumbra cone answers for theirs.
float shadowReuseClearance(float lowFp) { return 2.0 * lowFp; }

// The penumbra cone a shadow ray's estimate can feel, per unit of distance along it: within twice
// t / hardness of the ray (the improved estimate's k d / (t - y) stays at or above 1 while the
// field is there, as d is at least sqrt(3) / 2 of it).
float penumbraCone(float k) { return 2.0 / max(k, 1e-6); }
