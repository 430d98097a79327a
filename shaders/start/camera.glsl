// Rays start at the camera's near clip plane.
float startT(Ray r, vec2 pixel) { return r.tmin; }
