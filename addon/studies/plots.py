"""Benchmark figures: run time and evaluations against error with Pareto fronts, step-count heat
maps (the paper's Figure 5) and FLIP error maps (its Figure 8). Matplotlib, headless (Agg)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..core.fileio import atomic_write
from ..gpu import methods

METHOD_COLOURS = {e.name: e.colour for e in methods.CATALOG}


def _plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def pareto(points: list[tuple[float, float]]) -> list[tuple[float, float]]:
    """The points no other point beats on both axes (lower cost, lower error), by cost."""
    front, best = [], np.inf
    for cost, err in sorted(points):
        if err < best:
            front.append((cost, err))
            best = err
    return front


def _save(fig, path: Path):
    plt = _plt()
    atomic_write(Path(path), lambda tmp: fig.savefig(tmp, dpi=110, bbox_inches="tight", format="png"))
    plt.close(fig)


def time_vs_error(rows: list[dict], path: Path, spp: int = 1, shadows: bool = False) -> None:
    plt = _plt()
    scenes = list(dict.fromkeys(r["scene"] for r in rows))
    fig, axes = plt.subplots(len(scenes), 2, figsize=(11, 3.2 * len(scenes)), squeeze=False)
    from .tables import gpu_times
    absolute = gpu_times(rows)                # a CPU rasteriser's times: relative to sphere's only
    for i, scene in enumerate(scenes):
        sel = [r for r in rows if r["scene"] == scene and r["spp"] == spp and r["shadows"] == shadows
               and r.get("group") != "fixed"]
        gt_ms = next((r["frame_ms"] for r in sel if r["label"] == "sphere"), None)
        if not absolute and gt_ms:
            sel = [dict(r, frame_ms=r["frame_ms"] / gt_ms) for r in sel]
        time_label = "frame time (ms)" if absolute or not gt_ms else "frame time / sphere's"
        for j, (xkey, xlabel, ykey, ylabel) in enumerate((
                ("steps_per_pixel", "SDF evaluations / pixel", "flip", "mean FLIP (lower is better)"),
                ("frame_ms", time_label, "psnr_err", "100 - PSNR dB (lower is better)"))):
            ax = axes[i][j]
            pts = []
            for r in sel:
                if r["label"] == "sphere":
                    continue
                y = r["flip"] if ykey == "flip" else 100.0 - (r["psnr"] if r["psnr"] is not None else 100.0)
                x = r[xkey]
                pts.append((x, y))
                colour = METHOD_COLOURS.get(r["method"], "#888888")
                marker = "o" if r["group"] == "method" else ("s" if r["group"] == "ablation" else ".")
                ax.scatter([x], [y], c=colour, marker=marker, s=40 if marker != "." else 60, zorder=3)
                if r["group"] != "sweep":
                    ax.annotate(r["label"], (x, y), fontsize=7, xytext=(3, 3), textcoords="offset points")
            gt = next((r for r in sel if r["label"] == "sphere"), None)
            if gt is not None:
                ax.axvline(gt[xkey], color=METHOD_COLOURS[methods.GROUND_TRUTH], ls=":", lw=1)
                ax.annotate("sphere", (gt[xkey], ax.get_ylim()[1]), fontsize=7, rotation=90, va="top")
            front = pareto(pts)
            if front:
                ax.plot(*zip(*front), color="k", lw=1, alpha=0.6, zorder=2, label="Pareto front")
                ax.legend(fontsize=7, loc="upper right")
            ax.set_xlabel(xlabel)
            ax.set_ylabel(ylabel)
            ax.set_title(f"{scene}, spp {spp}, {'shadows' if shadows else 'no shadows'}", fontsize=9)
            ax.grid(alpha=0.3)
    fig.tight_layout()
    _save(fig, path)


def heat_maps(images: dict[str, np.ndarray], path: Path, title: str) -> None:
    """Primary-ray evaluations per pixel, one panel per method, one colour scale (Figure 5)."""
    plt = _plt()
    names = list(images)
    vmax = max(float(np.percentile(a, 99.5)) for a in images.values()) or 1.0
    fig, axes = plt.subplots(1, len(names), figsize=(3.2 * len(names), 2.3), squeeze=False)
    im = None
    for ax, name in zip(axes[0], names):
        im = ax.imshow(images[name][::-1], cmap="inferno", vmin=0, vmax=vmax)
        ax.set_title(f"{name}: {images[name].mean():.1f}/px", fontsize=8)
        ax.axis("off")
    fig.suptitle(title, fontsize=9)
    fig.colorbar(im, ax=axes[0].tolist(), shrink=0.8, label="evaluations")
    _save(fig, path)


def flip_maps(maps: dict[str, np.ndarray], path: Path, title: str) -> None:
    """FLIP error maps in the evaluator's magma colours, one panel per method (Figure 8)."""
    plt = _plt()
    names = list(maps)
    fig, axes = plt.subplots(1, len(names), figsize=(3.2 * len(names), 2.3), squeeze=False)
    for ax, name in zip(axes[0], names):
        img, mean = maps[name]
        ax.imshow(img)
        ax.set_title(f"{name}: FLIP {mean:.4f}", fontsize=8)
        ax.axis("off")
    fig.suptitle(title, fontsize=9)
    _save(fig, path)


def comparison(ref, test, path: Path, title: str) -> None:
    """One picture of a frame: the ground truth, the accelerated image, their FLIP error map (the
    evaluator's magma colours) and the accelerated primary rays' evaluations per pixel."""
    from ..eval import metrics
    plt = _plt()
    a, b = metrics.display(ref.rgba), metrics.display(test.rgba)
    flip_img = metrics.flip_error_image(np.ascontiguousarray(a[::-1]), np.ascontiguousarray(b[::-1]))
    mean_flip = metrics.flip(a, b)
    steps = test.steps / max(test.stats.spp, 1)
    h, w = a.shape[:2]
    fig, axes = plt.subplots(1, 4, figsize=(4 * 3.2, 3.2 * h / w + 0.6), squeeze=False)
    panels = [(a[::-1], f"ground truth ({ref.stats.method})"), (b[::-1], f"{test.stats.method}"),
              (flip_img, f"FLIP error {mean_flip:.4f}")]
    for ax, (img, label) in zip(axes[0], panels):
        ax.imshow(img)
        ax.set_title(label, fontsize=8)
        ax.axis("off")
    im = axes[0][3].imshow(steps[::-1], cmap="inferno", vmin=0, vmax=max(float(np.percentile(steps, 99.5)), 1.0))
    axes[0][3].set_title(f"evaluations per pixel: {steps.mean():.1f}", fontsize=8)
    axes[0][3].axis("off")
    fig.colorbar(im, ax=axes[0][3], shrink=0.8)
    fig.suptitle(title, fontsize=9)
    _save(fig, path)
