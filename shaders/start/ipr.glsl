// Rays start from the finest level of the inverted pyramid (the head start of their texel);
// shadow rays start at the surface, as the pyramid gives them nothing (as in its paper).

uniform sampler2D uPyramid;
uniform int uFinestFactor;

Start startT(Ray r, vec2 pixel) {
    vec4 h = texelFetch(uPyramid, ivec2(pixel) / uFinestFactor, 0);
    return Start(max(h.x, r.tmin), h.y);
}

#include "start/surface_shadows.glsl"
