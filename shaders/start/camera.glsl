// Rays start at the camera: primary rays at the near clip plane, shadow rays at the surface.

struct Start { float t; float side; };

Start startT(Ray r, vec2 pixel) { return Start(r.tmin, 0.0); }

#if SHADOWS
float shadowVisibility(int light, vec3 ro, vec3 rd, float tmin, float tmax, float k, float eps, inout float steps) {
    return softShadow(ro, rd, tmin, tmax, k, eps, steps);
}
#endif
