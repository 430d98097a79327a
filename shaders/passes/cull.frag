// Culling (addon/core/culling.py): for each tile of CULL_TILE x CULL_TILE pixels, the slots of
// the scene whose boxes meet the tile's frustum, widened by a pixel for the normals' samples.
// The full pass evaluates only those along its primary rays.

#include "lib/common.glsl"
#include "lib/sdf.glsl"
#include "generated/map.glsl"

layout(location = 0) out uvec4 outMask;

void main() {
    vec2 tile = floor(gl_FragCoord.xy);
    outMask = cullMask(pixelFrustum(tile * float(CULL_TILE) - 1.0, (tile + 1.0) * float(CULL_TILE) + 1.0, 0.0));
}
