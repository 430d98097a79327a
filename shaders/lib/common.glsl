// Shared by every pass: the scene data texture, node frames and materials, camera rays.
// Layout constants (NODE_XFORM, NODE_FACTOR, NODE_MAT, DATA_WIDTH_LOG2, LIGHT_BASE, ...)
// are injected as defines by addon/core/codegen.py, the one place that defines them.

uniform int uZero;         // always 0: keeps loops around map() from being unrolled

// Loop iterations this invocation has run, counted where they add up (the steps, the ranges of
// an instanced program, a written program's loops over members, a repetition's cells, a terrain's
// octaves). llvmpipe ends an invocation after 65,535 loop iterations in all (addon/eval/micro.py
// shows it), so the tracing loops stop at SDF_ITER_BUDGET and flag it (gCapped), rather than let
// the driver cut them off and leave garbage.
// A written program whose loops cannot add up to the cap (the renderer bounds them: ITER_GUARD 0)
// counts nothing.
bool gCapped = false;
#if ITER_GUARD
int gIters = 0;
#define ITERS(n) (gIters += (n))
#define ITERS_LEFT() (gIters < SDF_ITER_BUDGET)
#define ITERS_SPENT() gIters
#else
#define ITERS(n) 0
#define ITERS_LEFT() true
#define ITERS_SPENT() 0
#endif
vec2 gPixel = vec2(0.0);   // the full-resolution pixel being shaded (passes that have one)

// Scene data: a uniform block when it fits the driver's limit (DATA_UBO texels), else a
// float texture. The renderer picks; fetches from the block are the cheaper of the two.
#if DATA_UBO
layout(std140) uniform SceneData { vec4 uNodes[DATA_UBO]; };
vec4 D(int i) { return uNodes[i]; }
#else
uniform sampler2D uData;   // RGBA32F, DATA_WIDTH texels per row
vec4 D(int i) { return texelFetch(uData, ivec2(i & (DATA_WIDTH - 1), i >> DATA_WIDTH_LOG2), 0); }
#endif

// A point in a node's frame, from the three rows of its inverse transform. The generated code
// passes rows it read at fixed offsets (N<texel>, see core/codegen.py node_source); xf() reads
// them for a node block chosen at run time (the members of a loop).
vec3 xfRows(vec3 p, vec4 r0, vec4 r1, vec4 r2) {
    vec4 h = vec4(p, 1.0);
    return vec3(dot(r0, h), dot(r1, h), dot(r2, h));
}

vec3 xf(vec3 p, int b) {
    return xfRows(p, D(b + NODE_XFORM), D(b + NODE_XFORM + 1), D(b + NODE_XFORM + 2));
}

// Colour (rgb) and roughness (a) at local point q, from a primitive's two material texels:
// rgb + roughness, and the checker's rgb + square size (0: off); r0..r2 are the rows of the
// primitive's frame (what turns world lengths and directions into local ones). The checker is
// box-filtered over the footprint the shading point stands for (gFilterWidth world units wide,
// on the surface with normal gFilterNormal): the integral of each axis's square wave over the
// footprint's extent along it, so a far checker turns to its average instead of aliasing.
float gFilterWidth = 0.0;
vec3 gFilterNormal = vec3(0.0, 0.0, 1.0);

vec4 nodeMaterialRows(vec4 base, vec4 checker, vec3 q, vec4 r0, vec4 r1, vec4 r2) {
#if CHECKER
    if (checker.w > 0.0) {
        vec3 x = q / checker.w + vec3(0.0, 0.0, 0.25);     // the quarter shift keeps a plane at z = 0 off a boundary
        vec3 nl = vec3(dot(r0.xyz, gFilterNormal), dot(r1.xyz, gFilterNormal), dot(r2.xyz, gFilterNormal));
        float scale = length(nl);                         // local units per world unit along the normal
        nl /= max(scale, 1e-30);
        vec3 w = gFilterWidth * scale / checker.w * sqrt(max(vec3(1.0) - nl * nl, vec3(0.0))) + 1e-6;
        vec3 s = 1.0 - 2.0 * mod(floor(x), 2.0);          // each axis's square wave, unfiltered
        // filtered: (F(x + w/2) - F(x - w/2)) / w with F the triangle wave that integrates it, where w
        // is wide enough for float32 to resolve it
        vec3 f = 2.0 * (abs(fract((x - 0.5 * w) * 0.5) - 0.5) - abs(fract((x + 0.5 * w) * 0.5) - 0.5)) / w;
        vec3 i = mix(s, f, step(vec3(1e-3) * max(abs(x), vec3(1.0)), w));
        base.rgb = mix(base.rgb, checker.rgb, 0.5 - 0.5 * i.x * i.y * i.z);
    }
#endif
    return base;
}

vec4 nodeMaterial(int b, vec3 q) {
    return nodeMaterialRows(D(b + NODE_MAT), D(b + NODE_MAT + 1), q, D(b + NODE_XFORM), D(b + NODE_XFORM + 1),
                            D(b + NODE_XFORM + 2));
}

// ---- camera (Blender's model; the view plane is computed in addon/core/camera.py)

uniform mat4 uCamToWorld;   // orthonormal camera frame: looks down -Z, +Y up
uniform vec4 uViewplane;    // xmin, ymin, width, height: at unit distance (PERSP) or in metres (ORTHO)
uniform vec2 uFrameSize;    // full-resolution frame, pixels
uniform int uOrtho;
uniform vec2 uClip;         // clip start and end along the view axis

struct Ray {
    vec3 ro;
    vec3 rd;
    float tmin;
    float tmax;
    float fp0;      // footprint(t) = fp0 + fp1 * t: the width of one full-resolution pixel at t
    float fp1;
    float zscale;   // camera-space depth = t * zscale
};

// The ray through a point of the frame given in full-resolution pixel units (0..W, 0..H).
Ray cameraRay(vec2 pixel) {
    vec2 xy = uViewplane.xy + pixel / uFrameSize * uViewplane.zw;
    float pixelSize = uViewplane.z / uFrameSize.x;
    Ray r;
    if (uOrtho != 0) {
        r.ro = (uCamToWorld * vec4(xy, 0.0, 1.0)).xyz;
        r.rd = normalize(mat3(uCamToWorld) * vec3(0.0, 0.0, -1.0));
        r.tmin = uClip.x;
        r.tmax = uClip.y;
        r.fp0 = pixelSize;
        r.fp1 = 0.0;
        r.zscale = 1.0;
    } else {
        vec3 dc = normalize(vec3(xy, -1.0));
        float cosv = -dc.z;
        r.ro = uCamToWorld[3].xyz;
        r.rd = normalize(mat3(uCamToWorld) * dc);
        r.tmin = uClip.x / cosv;
        r.tmax = uClip.y / cosv;
        r.fp0 = 0.0;
        r.fp1 = pixelSize;
        r.zscale = cosv;
    }
    return r;
}

float footprint(Ray r, float t) { return r.fp0 + r.fp1 * t; }

// Result of a primary trace; status: SDF_TRACE_MISS, SDF_TRACE_HIT or SDF_TRACE_STEP_LIMIT (the step
// limit reached; addon/core/constants.py TraceStatus).
struct Trace {
    float t;
    float steps;
    int status;
    float side;     // -1 when the ray started inside a solid (it then finds the inner surface)
};

// Where a primary ray starts (startT(), from the method's start/*.glsl) and on which side of the
// surfaces (0: unknown, its first evaluation decides).
struct Start { float t; float side; };
