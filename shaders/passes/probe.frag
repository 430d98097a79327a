// Evaluates the scene's distance at points read from a texture: the GLSL side of the
// tests that compare every node kind with its numpy twin. One output texel per point.

#include "lib/common.glsl"
#include "lib/sdf.glsl"
#include "generated/map.glsl"

uniform sampler2D uPoints;   // xyz per texel
uniform int uVariant;        // which map function (core/constants.py MapVariant): map, mapMat (distance), mapPre

layout(location = 0) out vec4 outValue;   // distance, then mapMat's rgb

void main() {
    loadNodes(ALL_SLOTS);
    vec3 p = texelFetch(uPoints, ivec2(gl_FragCoord.xy), 0).xyz;
    if (uVariant == SDF_VARIANT_MAP_MAT) {
        SdfM m = mapMat(p);
        outValue = vec4(m.d, m.m.rgb);
    } else if (uVariant == SDF_VARIANT_MAP_PRE) {
        outValue = vec4(mapPre(p), 0.0, 0.0, 0.0);
    } else {
        outValue = vec4(map(p), 0.0, 0.0, 0.0);
    }
}
