// Rays start at the camera: primary rays at the near clip plane, shadow rays at the surface.

Start startT(Ray r, vec2 pixel) { return Start(r.tmin, 0.0); }

#include "start/surface_shadows.glsl"
