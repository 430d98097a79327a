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
measures the renderer itself.) The same cases on a GPU say what
holds there.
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
    ms: float
    note: str = ""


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
        for finish, label in (("moderngl", "moderngl's ctx.finish()"), ("ctypes", "glFinish through ctypes")):
            out.append(Case("GIL", f"the main thread's longest stall while another thread renders a warm Sponza "
                                   f"frame (480x270, 4 samples) waiting with {label}", _gil(finish)))
        return out
    finally:
        bench.release()


def table(cases: list[Case], device: str, size) -> str:
    lines = [f"{device}, {size[0]}x{size[1]}, the fastest of several runs of one draw:", "",
             "| what | case | ms |", "|---|---|---|"]
    lines += [f"| {c.group} | {c.label} | {c.ms:.2f} |" for c in cases]
    return "\n".join(lines)
