// One level of the inverted pyramid (Polychronakis et al. 2023): a cone per texel of
// 1/uLevelFactor of the resolution, marched from the filtered result of the coarser level
// (the smallest head start among the parent texel and its eight neighbours), or from the
// camera on the coarsest level. The finest level is the full pass's head start.

#include "lib/common.glsl"
#include "lib/sdf.glsl"
#include "generated/map.glsl"
#include "lib/cone.glsl"

uniform int uLevelFactor;        // this level's texels are uLevelFactor full-resolution pixels wide
uniform int uParentFactor;
uniform float uConeEps;
uniform int uPreMaxSteps;
#if HAS_PARENT
uniform sampler2D uParent;
#endif

layout(location = 0) out vec4 outLevel;   // head start t, side, evaluations

void main() {
    vec2 texel = floor(gl_FragCoord.xy);
#if CULL
    gMask = cullMask(pixelFrustum(texel * float(uLevelFactor) - 1.0, (texel + 1.0) * float(uLevelFactor) + 1.0, 0.0));
    loadNodes(gMask);
#else
    loadNodes(ALL_SLOTS);
#endif
    Ray r = cameraRay((texel + 0.5) * float(uLevelFactor));
    float halfDiagonal = float(uLevelFactor) * (uViewplane.z / uFrameSize.x) * SDF_PIXEL_HALF_DIAGONAL * SDF_CONE_MARGIN;
    float steps = 0.0;
    float t = r.tmin;
    float side;
#if HAS_PARENT
    ivec2 parent = ivec2((texel + 0.5) * float(uLevelFactor)) / uParentFactor;
    ivec2 size = textureSize(uParent, 0);
    t = SDF_FAR;
    for (int dy = -1; dy <= 1; dy++) {
        for (int dx = -1; dx <= 1; dx++) {
            ivec2 q = clamp(parent + ivec2(dx, dy), ivec2(0), size - 1);
            t = min(t, texelFetch(uParent, q, 0).x);
        }
    }
    side = texelFetch(uParent, parent, 0).y;
    t = max(t, r.tmin);
    if (t <= r.tmin) side = 0.0;       // the ray starts at the camera: its own first evaluation decides
#else
    side = 0.0;
#endif
    bool escaped;
    t = coneMarch(r, t, side, halfDiagonal, halfDiagonal, uConeEps, uPreMaxSteps, steps, escaped);
#if COUNT_PRIMITIVES
    outLevel = vec4(t, side, steps, gPrimEvals);
#else
    outLevel = vec4(t, side, steps, 0.0);
#endif
}
