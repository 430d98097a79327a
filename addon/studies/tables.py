"""Benchmark tables: per-scene cost against error, and the shapes of the paper's Tables 1 and 2."""
from __future__ import annotations

from collections import OrderedDict

from ..core.preset import PAPER_SCENES
from .report import markdown_table

SCENE_TITLES = {name: name.title() for name in PAPER_SCENES}


def _key(r):
    return (r["scene"], r["spp"], r["shadows"], r["width"], r["height"])


def largest_size(rows: list[dict]) -> list[dict]:
    """The rows of the largest frame size among them (the README's tables are of one size)."""
    w, h = max(((r["width"], r["height"]) for r in rows), key=lambda s: s[0] * s[1])
    return [r for r in rows if (r["width"], r["height"]) == (w, h)]


def _gt(rows, r):
    for q in rows:
        if _key(q) == _key(r) and q["label"] == "sphere":
            return q
    return None


def _psnr(r) -> str:
    return "inf" if r["psnr_infinite"] else f"{r['psnr']:.1f}"


def _title(scene: str) -> str:
    return SCENE_TITLES.get(scene, scene)


CPU_RENDERERS = ("llvmpipe", "softpipe", "swiftshader", "lavapipe")


def gpu_times(rows: list[dict]) -> bool:
    """Whether the frame times are a GPU's: a CPU rasteriser's (Mesa's llvmpipe) are shown only
    as ratios to sphere tracing on the same frame, never as absolute times."""
    return not any(any(c in str(r.get("device", "")).lower() for c in CPU_RENDERERS) for r in rows)


def _speedup(r, g) -> str:
    return f"{g['frame_ms'] / r['frame_ms']:.2f}x" if g and r["frame_ms"] > 0 else "-"


def _ms_per_meval(r, g, absolute: bool) -> str:
    """Frame time per million SDF evaluations: in ms on a GPU, else relative to sphere's."""
    mine, theirs = r.get("ms_per_million_evaluations"), g.get("ms_per_million_evaluations") if g else None
    if mine is None:
        return "-"
    if absolute:
        return f"{mine:.2f}"
    return f"{mine / theirs:.2f}" if theirs else "-"


def summary(rows: list[dict], spp: int = 1, shadows: bool = False, labels=None) -> str:
    """One row per scene and configuration: time, evaluations, their ratios to sphere, errors."""
    absolute = gpu_times(rows)
    conv = any(r.get("psnr_converged") is not None for r in rows)
    header = ["scene", "method"] + (["frame ms"] if absolute else []) + [
        "faster than sphere", "ms per M evals" if absolute else "time per eval / sphere's",
        "evals / px (pre + primary + shadow)", "fewer evals than sphere",
        "primitive evals / px", "untraced px", "PSNR dB", "SSIM", "FLIP", "missed px"] + (
        ["PSNR / FLIP vs converged", "adds over sphere (dB, FLIP)"] if conv else [])
    body = []
    for r in rows:
        if r["spp"] != spp or r["shadows"] != shadows or (labels and r["label"] not in labels):
            continue
        g = _gt(rows, r)
        body.append([
            _title(r["scene"]), r["label"]] + ([f"{r['frame_ms']:.0f}"] if absolute else []) + [
            _speedup(r, g), _ms_per_meval(r, g, absolute),
            f"{r['steps_per_pixel']:.1f} ({r['prepass_per_pixel']:.1f} + {r['primary_per_pixel']:.1f} + "
            f"{r['shadow_per_pixel']:.1f})",
            f"{g['steps_per_pixel'] / r['steps_per_pixel']:.2f}x" if g else "",
            f"{r['primitive_per_pixel']:.0f}" if r.get("primitive_per_pixel") is not None else "-",
            f"{100 * r.get('untraced_fraction', 0.0):.1f} %",
            _psnr(r), f"{r['ssim']:.5f}", f"{r['flip']:.5f}",
            f"{r['missed_pixels']} ({100 * r['missed_fraction']:.4f} %)"] + ([_converged(r), _added(r)] if conv else []))
    return markdown_table(header, body)


def _converged(r) -> str:
    if r.get("flip_converged") is None:
        return "-"
    p = r.get("psnr_converged")
    return f"{'inf' if p is None else f'{p:.2f}'} / {r['flip_converged']:.4f}"


def _added(r) -> str:
    if r.get("added_psnr_db") is None:
        return "-"
    return f"{r['added_psnr_db']:+.2f} dB, {100 * r['added_flip']:+.1f} %"


def accuracy(rows: list[dict], label: str = "skipping") -> str:
    """Against the converged image, per scene, shadow setting and sample count: sphere tracing's
    error, the method's, what the method adds (dB of PSNR and FLIP, relative), and its shadow-ray
    evaluations against sphere tracing's."""
    header = ["scene", "size", "shadows", "spp", "sphere: PSNR / FLIP", f"{label}: PSNR / FLIP", "adds (dB)",
              "adds (FLIP)", "fewer shadow evals than sphere"]
    body = []
    order = sorted((r for r in rows if r["label"] == label and r.get("added_psnr_db") is not None),
                   key=lambda r: (list(SCENE_TITLES).index(r["scene"]) if r["scene"] in SCENE_TITLES else 99,
                                  r["scene"], -r["width"], r["shadows"], r["spp"]))
    for r in order:
        g = _gt(rows, r)
        sh_g = g["shadow_per_pixel"] if g else 0.0
        sh_r = r["shadow_per_pixel"] + r.get("prepass_steps", {}).get("shadow", 0.0) / (r["width"] * r["height"])
        body.append([_title(r["scene"]), f"{r['width']}x{r['height']}", "on" if r["shadows"] else "off", str(r["spp"]),
                     _converged(g), _converged(r),
                     f"{r['added_psnr_db']:+.2f}", f"{100 * r['added_flip']:+.1f} %",
                     f"{sh_g / sh_r:.2f}x" if r["shadows"] and sh_r > 0 else "-"])
    return markdown_table(header, body)


def table1(rows: list[dict], labels: list[str]) -> str:
    """The paper's Table 1: frame time (ms; on a CPU rasteriser the speed-up over sphere tracing)
    per scene and method, for each spp and shadow setting."""
    absolute = gpu_times(rows)
    blocks = []
    combos = OrderedDict((( r["spp"], r["shadows"]), None) for r in rows)
    scenes = list(OrderedDict((r["scene"], None) for r in rows))
    for spp, shadows in combos:
        header = ["scene"] + labels
        body = []
        for s in scenes:
            cells = [_title(s)]
            for lab in labels:
                r = next((q for q in rows if q["scene"] == s and q["label"] == lab and q["spp"] == spp
                          and q["shadows"] == shadows), None)
                if r is None:
                    cells.append("-")
                elif absolute:
                    cells.append(f"{r['frame_ms']:.0f} ({r['steps_per_pixel']:.1f})")
                else:
                    cells.append(f"{_speedup(r, _gt(rows, r))} ({r['steps_per_pixel']:.1f})")
            body.append(cells)
        title = f"**{'SSAA x' + str(spp) if spp > 1 else 'No AA'}, {'shadows' if shadows else 'no shadows'}** " \
                + ("(frame ms; " if absolute else "(speed-up of the frame time over sphere; ") \
                + "SDF evaluations per pixel in brackets)"
        blocks.append(title + "\n\n" + markdown_table(header, body))
    return "\n\n".join(blocks)


def table2(rows: list[dict], labels=("W/O ET", "W/O SC", "ET & SC")) -> str:
    """The paper's Table 2: the ablation, per scene: FT, evaluations, PSNR, SSIM, FLIP."""
    header = ["scene", "metric"] + [f"{lab}, no shadows" for lab in labels] + [f"{lab}, shadows" for lab in labels]
    if gpu_times(rows):
        ft = ("FT (ms)", lambda r: f"{r['frame_ms']:.0f}")
    else:
        ft = ("FT, faster than sphere", lambda r: _speedup(r, _gt(rows, r)))
    scenes = list(OrderedDict((r["scene"], None) for r in rows))
    body = []
    for s in scenes:
        def get(lab, sh):
            return next((q for q in rows if q["scene"] == s and q["label"] == lab and q["spp"] == 1
                         and q["shadows"] == sh), None)
        for metric, fmt in (ft,
                            ("evals / px", lambda r: f"{r['steps_per_pixel']:.1f}"),
                            ("PSNR (dB)", _psnr), ("SSIM", lambda r: f"{r['ssim']:.5f}"),
                            ("FLIP", lambda r: f"{r['flip']:.6f}"),
                            ("missed px", lambda r: str(r["missed_pixels"]))):
            cells = [_title(s) if metric == ft[0] else "", metric]
            for sh in (False, True):
                for lab in labels:
                    r = get(lab, sh)
                    cells.append(fmt(r) if r else "-")
            body.append(cells)
    return markdown_table(header, body)


def device_line(rows: list[dict]) -> str:
    devices = sorted({r["device"] for r in rows})
    size = sorted({f"{r['width']}x{r['height']}" for r in rows})
    return f"Device: {', '.join(devices)}; frame {', '.join(size)}."


def bounds_table(rows: list[dict]) -> str:
    """Bounding volumes in map(): primitive evaluations with and without, the frame time, and the
    PSNR between the two images of the same method."""
    absolute = gpu_times(rows)
    header = ["scene", "shadows", "method", "primitive evals / px with bounds", "without", "fewer"] + (
        ["frame ms with", "without"] if absolute else []) + ["frame time with / without", "PSNR between the two (dB)"]
    body = []
    for on in rows:
        if not on["label"].endswith(":bounds=true") or on["spp"] != 1:
            continue
        off = next((q for q in rows if _key(q) == _key(on) and q["label"] == on["label"].replace(":bounds=true", "")),
                   None)
        if off is None or on.get("primitive_per_pixel") is None or off.get("primitive_per_pixel") is None:
            continue
        p = on.get("psnr_vs_bounded")
        body.append([_title(on["scene"]), "on" if on["shadows"] else "off", off["label"],
                     f"{on['primitive_per_pixel']:.0f}", f"{off['primitive_per_pixel']:.0f}",
                     f"{off['primitive_per_pixel'] / max(on['primitive_per_pixel'], 1e-9):.2f}x",
                     ] + ([f"{on['frame_ms']:.0f}", f"{off['frame_ms']:.0f}"] if absolute else []) + [
                     f"{on['frame_ms'] / max(off['frame_ms'], 1e-9):.2f}", "identical" if p is None else f"{p:.1f}"])
    return markdown_table(header, body)


def _find(rows, r, label):
    return next((q for q in rows if _key(q) == _key(r) and q["label"] == label), None)


def headline(rows: list[dict], spp: int, labels: list[str], skipping: str = "skipping",
             rivals: tuple[str, ...] = ("relaxed", "ipr")) -> str:
    """Per scene and shadow setting: each method's speed-up over plain sphere tracing with its
    evaluations per pixel, the fixed cost of the frame, sphere's time per evaluation against
    relaxed's; then what the shipped method buys over its rivals with the same culling."""
    absolute = gpu_times(rows)
    header = ["scene", "shadows"] + labels + ["fixed cost (share of sphere's frame)",
                                              "sphere's time per eval / relaxed's"]
    body = []
    for g in rows:
        if g["label"] != "sphere" or g["spp"] != spp:
            continue
        cells = [_title(g["scene"]), "on" if g["shadows"] else "off"]
        for lab in labels:
            r = _find(rows, g, lab)
            cells.append("-" if r is None else
                         (f"{r['frame_ms']:.0f} ms" if absolute and lab == "sphere" else _speedup(r, g))
                         + (f" ({r['steps_per_pixel']:.1f})" if r else ""))
        fixed = _find(rows, g, "fixed cost")
        cells.append(f"{100 * fixed['frame_ms'] / g['frame_ms']:.0f} %" if fixed else "-")
        rel = _find(rows, g, "relaxed")
        cells.append(f"{g['ms_per_million_evaluations'] / rel['ms_per_million_evaluations']:.2f}"
                     if rel and rel.get("ms_per_million_evaluations") else "-")
        body.append(cells)
    return markdown_table(header, body)


def shipped(rows: list[dict], spp: int, skipping: str, culled: str = ":cull=true",
            rivals: tuple[str, ...] = ("relaxed", "ipr")) -> str:
    """The shipped method against plain sphere tracing and its rivals with the same culling as it:
    speed-ups, primitive evaluations, missed surfaces and PSNR against same-spp sphere."""
    header = ["scene", "shadows", "faster than sphere"] + [f"faster than {r}" for r in rivals] + [
        "primitive evals / px: sphere / it", "missed px", "PSNR dB"]
    body = []
    for r in rows:
        if r["label"] != skipping or r["spp"] != spp:
            continue
        g = _gt(rows, r)
        same = culled if r["settings"].get("cull") else ""
        cells = [_title(r["scene"]), "on" if r["shadows"] else "off", _speedup(r, g)]
        for rival in rivals:
            q = _find(rows, r, rival + same) or _find(rows, r, rival)
            cells.append(f"{q['frame_ms'] / r['frame_ms']:.2f}x" if q else "-")
        pp = (g or {}).get("primitive_per_pixel"), r.get("primitive_per_pixel")
        cells.append(f"{pp[0] / pp[1]:.1f}x ({pp[0]:.0f} / {pp[1]:.0f})" if None not in pp and pp[1] else "-")
        cells += [f"{r['missed_pixels']} ({100 * r['missed_fraction']:.4f} %)", _psnr(r)]
        body.append(cells)
    return markdown_table(header, body)


def front(rows: list[dict], spp: int = 1, skipping: str = "skipping",
          rivals: tuple[str, ...] = ("sphere", "relaxed", "ipr")) -> str | None:
    """The README's one table: per scene and shadow setting at the largest size, how much faster
    the shipped method is than each rival, its evaluations per pixel against sphere tracing's, and
    the error it adds over sphere tracing against the converged image (the measure the defaults
    were chosen on). None without the shipped method's rows."""
    rows = largest_size(rows)
    body = []
    for r in rows:
        if r["label"] != skipping or r["spp"] != spp:
            continue
        g = _gt(rows, r)
        cells = [_title(r["scene"]), "on" if r["shadows"] else "off"]
        for rival in rivals:
            q = _find(rows, r, rival)
            cells.append(f"{q['frame_ms'] / r['frame_ms']:.2f}x" if q and r["frame_ms"] > 0 else "-")
        cells.append(f"{g['steps_per_pixel']:.1f} -> {r['steps_per_pixel']:.1f}" if g else "-")
        cells.append("-" if r.get("added_psnr_db") is None else
                     f"{r['added_psnr_db']:+.2f} dB / {100 * r['added_flip']:+.1f} %")
        body.append(cells)
    if not body:
        return None
    header = ["scene", "shadows"] + [f"faster than {rival}" for rival in rivals] + [
        f"evaluations / px: sphere -> {skipping}", "error added against the converged image: PSNR / FLIP"]
    return markdown_table(header, body)
