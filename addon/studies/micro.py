"""Microbenchmarks of the GL driver: the facts the shaders are written around, measured.

Each case is a full-screen fragment pass with a known amount of work, timed with the
driver's own finish() around one draw (the fastest of several: on a shared CPU the fastest
run is the least disturbed). On Mesa's llvmpipe 22.3 they show (README, "where the time
goes"): an `if` runs its body whether or not any lane takes it, and so does `discard`;
a loop runs its body once more, masked, after its last lane leaves at the top (a do-while
tested at the end does not); every read of a uniform in a fragment shader is a gather per
lane, so reading data costs several times the arithmetic it feeds, while reading it once
into locals costs it once; and a renderer thread that waits for the driver with moderngl's
ctx.finish() stalls every other Python thread (Blender's interface) for the whole frame, where
glFinish called through ctypes lets go of the GIL. (A bare draw and ctx.finish() in a thread of its
own did not stall here; the renderer's frame, its uploads, passes and reads, does: the GIL case
measures the renderer itself.) And what instanced programs are written around: an invocation runs at
most 65,535 loop iterations, counted over all its loops (the loop cap); Mesa's compile time grows
exponentially with loops in sequence at the top of a function and linearly inside a loop; the first
draw after a data texture changed between a power-of-two height and another builds the program's
code again (a variant); an instanced frame reads its data faster from the uniform block than from a
texture. The same cases on a GPU say what holds there.
"""
from __future__ import annotations

import threading
import time
from dataclasses import dataclass

import numpy as np

VS = ("#version 410 core\nvoid main() { vec2 p = vec2(float((gl_VertexID << 1) & 2), float(gl_VertexID & 2));"
      " gl_Position = vec4(p * 2.0 - 1.0, 0.0, 1.0); }")
HEAVY = "x = sin(x * 1.7 + 0.3) * 0.9 + cos(x * 0.3);\n" * 32       # about 1 ms of work per copy per 1 Mpx
SPHERES = 24


@dataclass
class Case:
    group: str
    label: str
    ms: float                 # the measure (milliseconds unless `unit` says otherwise)
    note: str = ""
    unit: str = "ms"


def _fragment(decl: str, body: str) -> str:
    return f"#version 410 core\n{decl}\nout vec4 o;\nvoid main() {{ float x = gl_FragCoord.x * 0.001;\n{body}\no = vec4(x); }}"


class _Bench:
    def __init__(self, ctx, size, runs):
        self.ctx, self.size, self.runs = ctx, size, runs
        self.target = ctx.texture(size, 4, dtype="f4")
        self.fbo = ctx.framebuffer([self.target])
        self.ubo = ctx.buffer(np.random.default_rng(1).random((5 * SPHERES, 4)).astype("f4").tobytes())

    def time(self, fragment: str, uniforms: dict | None = None) -> float:
        prog = self.ctx.program(vertex_shader=VS, fragment_shader=fragment)
        try:
            if "SceneData" in prog:
                prog["SceneData"].binding = 0
                self.ubo.bind_to_uniform_block(0)
            for k, v in (uniforms or {}).items():
                if k in prog:
                    prog[k].value = v
            vao = self.ctx.vertex_array(prog, [])
            self.fbo.use()
            best = float("inf")
            for i in range(self.runs + 1):               # the first run builds the driver's variants
                self.ctx.finish()
                t0 = time.perf_counter()
                vao.render(vertices=3)
                self.ctx.finish()
                if i:
                    best = min(best, (time.perf_counter() - t0) * 1e3)
            vao.release()
            return best
        finally:
            prog.release()

    def release(self):
        self.fbo.release()
        self.target.release()
        self.ubo.release()


def _sphere_map(read) -> str:
    """map() of SPHERES spheres whose rows, radius and factor come from read(i) (a vec4 expression)."""
    body = "\n".join(
        f"    {{ vec4 h = vec4(p, 1.0); vec3 q = vec3(dot({read(5 * i)}, h), dot({read(5 * i + 1)}, h), "
        f"dot({read(5 * i + 2)}, h)); d = min(d, (length(q) - {read(5 * i + 4)}.x) * {read(5 * i + 3)}.x); }}"
        for i in range(SPHERES))
    return f"float map(vec3 p) {{ float d = 1e30;\n{body}\n    return d; }}"


def _reads(bench: _Bench, steps: int) -> list[Case]:
    loop = ("vec3 ro = vec3(0.0, -5.0, 0.5) + vec3(gl_FragCoord.x * 1e-6); "
            "vec3 rd = normalize(vec3(gl_FragCoord.xy / 1000.0 - 0.5, 1.0).xzy); float t = 0.0; int i = 0; "
            f"do {{ t += max(map(ro + t * rd), 0.01); }} while (++i < {steps});\nx = t;")
    ubo = f"layout(std140) uniform SceneData {{ vec4 uNodes[{5 * SPHERES}]; }};"
    consts = ",".join(f"vec4({0.1 * (i % 5) + 0.01}, {0.02 * i}, 0.3, 1.0)" for i in range(5 * SPHERES))
    globals_ = "".join(f"vec4 g{i};\n" for i in range(5 * SPHERES))
    preload = "".join(f"g{i} = uNodes[{i}]; " for i in range(5 * SPHERES))
    cases = [
        ("read from a uniform block at every step", ubo + "\n" + _sphere_map(lambda i: f"uNodes[{i}]"), loop),
        ("read once into locals, then the steps", ubo + "\n" + globals_ + _sphere_map(lambda i: f"g{i}"),
         preload + loop),
        ("the same values as constants (no reads)", f"const vec4 uNodes[{5 * SPHERES}] = vec4[]({consts});\n"
         + _sphere_map(lambda i: f"uNodes[{i}]"), loop),
    ]
    return [Case("reads", f"{SPHERES} spheres, {steps} steps: {label}", bench.time(_fragment(decl, body)))
            for label, decl, body in cases]


def _loop_cap(ctx) -> list[Case]:
    """How many iterations llvmpipe lets an invocation run: nested loops of 100 x 700 (70,000), and 60,000
    nested then 10,000 in a loop after them. It is one count over every loop of the invocation (65,535), not
    one per loop: the second loop ran only what the first left."""
    frag = """#version 410 core
uniform int uOuter; uniform int uInner; uniform int uSeq;
out vec4 o;
void main() {
    float n = 0.0; int i = 0;
    do { int j = 0; do { n += 1.0; } while (++j < uInner); } while (++i < uOuter);
    float m = 0.0; int k = 0;
    if (uSeq > 0) do { m += 1.0; } while (++k < uSeq);
    o = vec4(n, m, 0.0, 0.0);
}"""
    prog = ctx.program(vertex_shader=VS, fragment_shader=frag)
    tex = ctx.texture((4, 4), 4, dtype="f4")
    fbo = ctx.framebuffer([tex])
    vao = ctx.vertex_array(prog, [])
    out = []
    try:
        for outer, inner, seq in ((100, 600, 0), (100, 700, 0), (100, 600, 10000)):
            prog["uOuter"].value, prog["uInner"].value = outer, inner
            if "uSeq" in prog:
                prog["uSeq"].value = seq
            fbo.use()
            vao.render(vertices=3)
            ctx.finish()
            ran = np.frombuffer(tex.read(), dtype="f4").reshape(4, 4, 4)[0, 0]
            what = f"{outer} x {inner} nested" + (f", then {seq} in a loop after them" if seq else "")
            out.append(Case("loop cap", f"iterations run of {what} ({outer * inner + seq} asked)",
                            float(ran[0] + ran[1]), unit="iterations"))
    finally:
        vao.release()
        fbo.release()
        tex.release()
        prog.release()
    return out


def _compile_cliff(ctx) -> list[Case]:
    """Compile and first draw of a fragment shader with n short loops in sequence (each a range of an
    instanced program's members: a count from data, a function call), at the top of main() and inside a
    loop of one pass: Mesa's time grows exponentially with loops in sequence outside any loop, linearly
    inside one (core/instanced.py wraps the root's loops so). A constant unique to each run keeps Mesa's
    disk cache from answering."""
    import random
    out = []
    tex = ctx.texture((64, 64), 4, dtype="f4")
    fbo = ctx.framebuffer([tex])
    data = ctx.texture((64, 1), 4, np.zeros((64, 4), "f4").tobytes(), dtype="f4")
    try:
        for wrapped in (False, True):
            for n in (6, 10, 12):
                salt = random.random()
                fns = "".join(f"float s{i}(vec3 p, int b) {{ vec4 a = texelFetch(uData, ivec2(b, 0), 0); "
                              f"return length(p - a.xyz) - {i + 1}.0 * {salt}; }}\n" for i in range(n))
                loops = "".join(f"{{ ivec4 r = ivec4(texelFetch(uData, ivec2({i}, 0), 0)); int k = r.x; int e = r.x + r.y; "
                                f"if (k < e) do {{ acc = min(acc, s{i}(p, k)); }} while (++k < e); }}\n"
                                for i in range(n))
                body = (f"int once = uZero; do {{ {loops} }} while (++once < 1);" if wrapped else loops)
                frag = (f"#version 410 core\nuniform sampler2D uData; uniform int uZero;\n{fns}out vec4 o;\n"
                        f"void main() {{ vec3 p = vec3(gl_FragCoord.xy * 0.01, 0.0); float acc = 1e30;\n{body}\n"
                        f"o = vec4(acc); }}")
                t0 = time.perf_counter()
                prog = ctx.program(vertex_shader=VS, fragment_shader=frag)
                vao = ctx.vertex_array(prog, [])
                data.use(0)
                fbo.use()
                vao.render(vertices=3)
                ctx.finish()
                ms = (time.perf_counter() - t0) * 1e3
                vao.release()
                prog.release()
                where = "inside a loop of one pass" if wrapped else "at the top of main()"
                out.append(Case("compile", f"{n} range loops in sequence {where}: compile and first draw", ms))
    finally:
        fbo.release()
        tex.release()
        data.release()
    return out


def _dynamic_reads(bench) -> list[Case]:
    """24 spheres read at every one of 8 steps at an index the data give (an instanced program's members),
    from a uniform block and from a float texture."""
    loop = ("vec3 ro = vec3(0.0, -5.0, 0.5) + vec3(gl_FragCoord.x * 1e-6); "
            "vec3 rd = normalize(vec3(gl_FragCoord.xy / 1000.0 - 0.5, 1.0).xzy); float t = 0.0; int i = 0; "
            "do { t += max(map(ro + t * rd), 0.01); } while (++i < 8);\nx = t;")
    base = "uniform int uZero;\nint base(int i) { return (i * 5) + uZero; }\n"
    ubo = f"layout(std140) uniform SceneData {{ vec4 uNodes[{5 * SPHERES}]; }};\n" + base
    tex = "uniform sampler2D uTex;\n" + base
    out = [Case("reads", f"{SPHERES} spheres, 8 steps, at an index from data: from a uniform block",
                bench.time(_fragment(ubo + _sphere_map(lambda i: f"uNodes[base({i // 5}) + {i % 5}]"), loop))),
           Case("reads", f"{SPHERES} spheres, 8 steps, at an index from data: from a float texture",
                bench.time(_fragment(tex + _sphere_map(lambda i: f"texelFetch(uTex, ivec2(base({i // 5}) + {i % 5}, 0), 0)"),
                                     loop)))]
    return out


def _variant(ctx, size=(480, 270)) -> list[Case]:
    """A draw after the data texture grew from 3 rows to 4 (a power of two) and to 5: llvmpipe builds the
    program's code again for a texture state it has not met (power-of-two sizes are part of it), so the
    renderer allocates its data textures a power of two rows high (gpu/renderer.py _pot_rows)."""
    frag = _fragment("uniform sampler2D uTex;\n" + _sphere_map(lambda i: f"texelFetch(uTex, ivec2({i}, 0), 0)"),
                     "vec3 ro = vec3(0.0, -5.0, 0.5); vec3 rd = normalize(vec3(gl_FragCoord.xy / 1000.0 - 0.5, 1.0).xzy);"
                     " float t = 0.0; int i = 0; do { t += max(map(ro + t * rd), 0.01); } while (++i < 8); x = t;")
    prog = ctx.program(vertex_shader=VS, fragment_shader=frag)
    vao = ctx.vertex_array(prog, [])
    target = ctx.texture(size, 4, dtype="f4")
    fbo = ctx.framebuffer([target])
    out = []
    try:
        for rows, label in ((3, "the first draw (3 rows)"), (3, "again, 3 rows"), (4, "4 rows, a power of two"),
                            (4, "again, 4 rows"), (5, "5 rows"), (8, "8 rows, a power of two")):
            tex = ctx.texture((128, rows), 4, np.zeros((rows, 128, 4), "f4").tobytes(), dtype="f4")
            tex.use(0)
            fbo.use()
            ctx.finish()
            t0 = time.perf_counter()
            vao.render(vertices=3)
            ctx.finish()
            out.append(Case("variants", f"24-sphere pass, data texture of {label}", (time.perf_counter() - t0) * 1e3))
            tex.release()
    finally:
        vao.release()
        fbo.release()
        target.release()
        prog.release()
    return out


def _instanced_data(size=(480, 270), runs: int = 3) -> list[Case]:
    """An instanced program's frame (the random layout of 25 objects, skipping, with lists) with its data
    in the uniform block and in a float texture, warm, the fastest of `runs` each in turn: the renderer
    keeps them in the block while they fit (gpu/renderer.py ubo_texels)."""
    from ..gpu.renderer import Renderer
    from ..gpu.settings import method_defaults
    from .scaling_scenes import random_layout
    scene = random_layout(25)
    s = method_defaults("skipping").with_(layout="instanced")
    best = {}
    renderers = {}
    try:
        for where in ("block", "texture"):
            r = renderers[where] = Renderer()
            r.instanced_ubo_allowed = where == "block"
            r.render(scene, s, size=size)
            best[where] = float("inf")
        for _ in range(runs):
            for where, r in renderers.items():
                best[where] = min(best[where], r.render(scene, s, size=size).stats.frame_ms)
    finally:
        for r in renderers.values():
            r.release()
    return [Case("reads", f"an instanced frame (random layout, 25 objects, {size[0]}x{size[1]}), its data in a {w}",
                 best[w]) for w in ("block", "texture")]


def _gil(finish: str, size=(480, 270)) -> float:
    """The main thread's longest wait between 2 ms sleeps while another thread renders a warm
    Sponza frame (4 samples) with the add-on's renderer, waiting for the driver with `finish`
    ("moderngl": its ctx.finish(); "ctypes": glFinish through ctypes, as the renderer does)."""
    from ..core import preset
    from ..gpu.renderer import Renderer
    warm, done, err = threading.Event(), threading.Event(), []

    def work():
        r = None
        try:
            r = Renderer(finish=(lambda ctx: ctx.finish()) if finish == "moderngl" else None)
            scene = preset.load("sponza").with_render(spp=4)
            r.render(scene, size=size)                    # compiles and builds the variants, untimed
            warm.set()
            r.render(scene, size=size)
        except Exception as e:                           # reported on the main thread
            err.append(e)
        finally:
            if r is not None:
                r.release()
            warm.set()
            done.set()

    t = threading.Thread(target=work)
    t.start()
    warm.wait()
    longest, last = 0.0, time.perf_counter()
    while not done.is_set():
        time.sleep(0.002)
        now = time.perf_counter()
        longest, last = max(longest, now - last), now
    t.join()
    if err:
        raise err[0]
    return longest * 1e3


def run(size=(960, 540), runs: int = 4, ctx=None) -> list[Case]:
    import moderngl
    ctx = ctx or moderngl.create_context(standalone=True, backend="egl", require=410)
    bench = _Bench(ctx, size, runs)
    try:
        t = bench.time
        flag = "uniform float uFlag;"
        out = [Case("branches", "nothing", t(_fragment(flag, ""))),
               Case("branches", "the work, always", t(_fragment(flag, HEAVY))),
               Case("branches", "if (false for every pixel) { the work }",
                    t(_fragment(flag, f"if (uFlag > 0.5) {{ {HEAVY} }}"), {"uFlag": 0.0})),
               Case("branches", "if (false, per pixel) { the work }",
                    t(_fragment(flag, f"if (gl_FragCoord.x < uFlag) {{ {HEAVY} }}"), {"uFlag": -1.0})),
               Case("branches", "if (false) { a loop of 8 times the work }",
                    t(_fragment(flag + " uniform int uN;", f"if (uFlag > 0.5) {{ int k = 0; do {{ {HEAVY} }} "
                                                          f"while (++k < uN); }}"), {"uFlag": 0.0, "uN": 8})),
               Case("branches", "discard every pixel, then the work",
                    t(_fragment(flag, f"if (uFlag < 0.5) discard; {HEAVY}"), {"uFlag": 0.0}))]
        decl = "uniform int uN;"
        for n in (0, 1, 4):
            out.append(Case("loops", f"for (k < {n}) {{ the work }}",
                            t(_fragment(decl, f"for (int k = 0; k < uN; k++) {{ {HEAVY} }}"), {"uN": n})))
        for n in (1, 4):
            out.append(Case("loops", f"do {{ the work }} while (++k < {n})",
                            t(_fragment(decl, f"int k = 0; do {{ {HEAVY} }} while (++k < uN);"), {"uN": n})))
        for steps in (1, 8):
            out += _reads(bench, steps)
        out += _dynamic_reads(bench)
        out += _loop_cap(ctx)
        out += _compile_cliff(ctx)
        out += _variant(ctx)
        out += _instanced_data(size=(min(size[0], 480), min(size[1], 270)))
        for finish, label in (("moderngl", "moderngl's ctx.finish()"), ("ctypes", "glFinish through ctypes")):
            out.append(Case("GIL", f"the main thread's longest stall while another thread renders a warm Sponza "
                                   f"frame (480x270, 4 samples) waiting with {label}", _gil(finish)))
        return out
    finally:
        bench.release()


def table(cases: list[Case], device: str, size) -> str:
    lines = [f"{device}, {size[0]}x{size[1]}, the fastest of several runs of one draw (the compile and variant "
             f"cases: one run each):", "", "| what | case | measure |", "|---|---|---|"]
    lines += [f"| {c.group} | {c.label} | {c.ms:.2f}{'' if c.unit == 'ms' else ''} {c.unit} |" if c.unit == "ms" else
              f"| {c.group} | {c.label} | {c.ms:,.0f} {c.unit} |" for c in cases]
    return "\n".join(lines)
