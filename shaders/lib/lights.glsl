// Lights from the data texture (packed by addon/core/lights.py): direction, distance,
// irradiance at normal incidence and shadow hardness for a shading point. Each light
// type's code is compiled only when the scene has a light of that type. The type ids
// (SDF_LIGHT_SUN, ...) and SDF_PI come from addon/core/constants.py.

uniform float uShadowTMax;     // how far a shadow ray toward a sun travels
uniform float uShadowHardnessMax;
uniform int uShadowMaxSteps;
uniform float uShadowCutoff;   // accelerated shadows stop once the penumbra estimate is below this

bool isSun(int i) { return int(D(LIGHT_BASE + i * LIGHT_TEXELS).w + 0.5) == SDF_LIGHT_SUN; }

// One light's contribution: direction to it, distance, irradiance at normal incidence, hardness.
struct LightSample { vec3 L; float dist; vec3 E; float k; bool shadows; };

LightSample lightSample(int i, vec3 p) {
    int b = LIGHT_BASE + i * LIGHT_TEXELS;
    vec4 l0 = D(b), l1 = D(b + 1), l2 = D(b + 2), l3 = D(b + 3);
    int type = int(l0.w + 0.5);
    LightSample s = LightSample(vec3(0.0, 0.0, 1.0), 0.0, vec3(0.0), 1.0, false);
    s.shadows = l2.w > 0.5;
#if HAS_SUN
    if (type == SDF_LIGHT_SUN) {
        s.L = -l1.xyz;
        s.dist = uShadowTMax;
        s.E = l2.rgb;
        s.k = min(1.0 / max(l3.z, 1e-12), uShadowHardnessMax);
        return s;
    }
#endif
#if HAS_POINT || HAS_SPOT || HAS_AREA
    // positional lights: point, and the shared part of spot and area
    vec3 dl = l0.xyz - p;
    s.dist = max(length(dl), 1e-9);
    s.L = dl / s.dist;
    s.k = min(s.dist / max(l1.w, 1e-12), uShadowHardnessMax);
    s.E = l2.rgb / (4.0 * SDF_PI * s.dist * s.dist);
#if HAS_SPOT
    if (type == SDF_LIGHT_SPOT) {
        float cosOuter = l3.x;
        float x = dot(-s.L, l1.xyz);
        float blend = max(l3.y * (1.0 - cosOuter), 1e-6);
        s.E *= smoothstep(0.0, 1.0, (x - cosOuter) / blend);
    }
#endif
#if HAS_AREA
    if (type == SDF_LIGHT_AREA) {
        s.E = l2.rgb / (SDF_PI * s.dist * s.dist) * max(dot(-s.L, l1.xyz), 0.0);
    }
#endif
#endif
    return s;
}
