// Sampled distance grids (a mesh or an OpenVDB level set: addon/core/grids.py, which mirrors this in
// numpy). Every grid of the scene lies in one 3D texture, side by side; a node's derived values say
// where its grid is and what its nodes are. Inside the box of the nodes: the trilinear sample
// (texel centres at the nodes); outside: max(distance to the box, the sample at the nearest point of
// the box less the way to it), a bound on the distance.

uniform sampler3D uGrids;

float sdGrid(vec3 p, vec3 origin, vec3 nodes, vec3 atlas, float voxel) {
    vec3 hi = origin + (nodes - 1.0) * voxel;
    vec3 c = clamp(p, origin, hi);
    float away = length(p - c);
    vec3 g = (c - origin) / voxel;
    vec3 uv = (atlas + g + 0.5) / vec3(textureSize(uGrids, 0));
    float inside = textureLod(uGrids, uv, 0.0).r;
    return away > 0.0 ? max(away, inside - away) : inside;
}
