// The oracle (benchmark only): every ray starts just before the ground truth's hit, a
// margin of uOracleMargin pixel footprints in front of it: the floor any head start can
// reach. Rays the ground truth saw miss start at the far end.

uniform sampler2D uOracleT;      // the ground truth's t along each pixel's centre ray (SDF_FAR: miss)
uniform float uOracleMargin;

Start startT(Ray r, vec2 pixel) {
    float t = texelFetch(uOracleT, ivec2(pixel), 0).x;
    if (t >= SDF_FAR) return Start(r.tmax, 1.0);
    return Start(max(r.tmin, t - uOracleMargin * footprint(r, t)), texelFetch(uOracleT, ivec2(pixel), 0).y);
}

#include "start/surface_shadows.glsl"
