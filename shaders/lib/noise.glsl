// Value noise on an integer hash (numpy twin: addon/core/kinds/procedural.py, bit for bit
// in the hash) and the terrain built from its octaves. Z is up; the heightfield lies over
// the local XY plane.

uint hash2(ivec2 c, uint seed) {
    uint h = (uint(c.x) * 0x8DA6B343u) ^ (uint(c.y) * 0xD8163841u) ^ (seed * 0xCB1AB31Fu);
    h ^= h >> 16;
    h *= 0x7FEB352Du;
    h ^= h >> 15;
    h *= 0x846CA68Bu;
    h ^= h >> 16;
    return h;
}

float latticeValue(ivec2 c, uint seed) { return float(hash2(c, seed) >> 8) * (2.0 / 16777216.0) - 1.0; }

// C2 value noise in [-1, 1]; its slope is at most 3.75 (15/8 fade slope times 2).
float valueNoise(vec2 x, uint seed) {
    vec2 fl = floor(x);
    vec2 t = x - fl;
    ivec2 c = ivec2(fl);
    float a = latticeValue(c, seed);
    float b = latticeValue(c + ivec2(1, 0), seed);
    float cc = latticeValue(c + ivec2(0, 1), seed);
    float d = latticeValue(c + ivec2(1, 1), seed);
    vec2 u = t * t * t * (t * (t * 6.0 - 15.0) + 10.0);
    float ab = a + (b - a) * u.x;
    return ab + ((cc + (d - cc) * u.x) - ab) * u.y;
}

// BOUND. Vertical distance to a heightfield of `octaves` octaves (each at twice the
// frequency and half the amplitude, rotated against lattice artefacts). Steeper than 1 on
// slopes: the catalog's step factor is 1/sqrt(1 + G^2), G = 3.75 * amplitude * frequency
// * octaves. Well above the highest possible peak (by a margin of a tenth of the
// amplitude, so that the cheap value never reaches zero and fakes a surface) it returns
// the distance to that level without evaluating the noise.
float sdTerrain(vec3 p, float amplitude, float frequency, float octaves, float seed) {
    int n = int(octaves + 0.5);
    float hmax = amplitude * (2.0 - exp2(1.0 - float(n)));
    if (p.z > 1.1 * hmax) return p.z - hmax;
    vec2 x = p.xy * frequency;
    float h = 0.0;
    float amp = amplitude;
    uint s = uint(seed + 0.5);
    int i = 0;
    do {                        // (at least one octave; tested at the end: see trace/sphere.glsl)
        h += amp * valueNoise(x, s + uint(i) * 1013u);
        x = vec2(0.8 * x.x - 0.6 * x.y, 0.6 * x.x + 0.8 * x.y) * 2.0;
        amp *= 0.5;
    } while (++i < n);
    ITERS(n);
    return p.z - h;
}
