// What the pre-pass and the full pass that reads it agree on about the low-res buffer.

uniform int uLowFactor;            // texels are uLowFactor x uLowFactor full-resolution pixels
uniform float uShadowEarlyEps;     // scene units; the pre-pass shadow rays stop this close to an occluder

float lowFootprint(Ray r, float t) { return float(uLowFactor) * footprint(r, t); }

// The texel's ray, through its centre.
Ray texelRay(ivec2 texel) { return cameraRay((vec2(texel) + 0.5) * float(uLowFactor)); }

// A low-res shadow ray stops this close to an occluder, and only beyond four times this
// distance from its origin (closer, it sees its own surface). Two low-res footprints on
// top of the setting: full-resolution rays whose origins lie within that of the low-res
// origin (twice as close for lights at a finite distance) cannot have passed an occluder
// in the part they skip.
float shadowEarlyEps(float lowFp) { return uShadowEarlyEps + 2.0 * lowFp; }
