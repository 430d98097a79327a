// Shadow rays that start at the surface and trace in full: the shadows of every start but
// start/headstart.glsl's, which has a pre-pass to skip from.

#if SHADOWS
float shadowVisibility(int light, vec3 ro, vec3 rd, float tmin, float tmax, float k, float eps, inout float steps) {
    return softShadow(ro, rd, tmin, tmax, k, eps, steps);
}
#endif
