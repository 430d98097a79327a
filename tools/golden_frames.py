"""Golden frames: render every preset with the benchmark's methods at a small size and keep the
images and step counts, or compare them with kept ones bit for bit. A refactor that must not change
what the benchmark measures runs `save` before and `check` after:

    .venv/bin/python tools/golden_frames.py save /tmp/golden.npz
    ... change the code ...
    .venv/bin/python tools/golden_frames.py check /tmp/golden.npz

The methods are the README benchmark's (Makefile BENCH_SPP1), with shadows off and on; every
frame's rgba, depth and per-pixel step counts must be identical."""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from addon.core import preset  # noqa: E402
from addon.studies.bench import parse_config  # noqa: E402
from addon.gpu.renderer import Renderer  # noqa: E402

SIZE = (96, 54)
METHODS = ("sphere", "enhanced", "relaxed", "ipr", "ipr:cull=true", "skipping", "skipping:cull=true",
           "skipping:head_start=paper", "skipping:full_trace=sphere", "skipping:bounds=true",
           "skipping:lowres_factor=8", "skipping:shadow_prepass=on", "skipping:layout=instanced")


def frames() -> dict[str, np.ndarray]:
    out = {}
    renderer = Renderer()
    for path in sorted((ROOT / "presets").glob("*.json")) + [ROOT / "presets/assets/mesh_blend.json"]:
        base = preset.load(path)
        for shadows in (False, True):
            scene = base.with_render(shadows=shadows, spp=1)
            for spec in METHODS:
                frame = renderer.render(scene, parse_config(spec).settings, size=SIZE)
                key = f"{path.stem}/{spec}/shadows={shadows}"
                for name in ("rgba", "depth", "steps", "shadow_steps", "step_limit"):
                    out[f"{key}/{name}"] = getattr(frame, name)
                out[f"{key}/prepass"] = np.array([frame.stats.prepass_steps.primary,
                                                  frame.stats.prepass_steps.shadow])
    return out


def main(argv):
    if len(argv) != 2 or argv[0] not in ("save", "check"):
        print(__doc__)
        return 2
    now = frames()
    if argv[0] == "save":
        np.savez_compressed(argv[1], **now)
        print(f"kept {len(now)} arrays in {argv[1]}")
        return 0
    kept = dict(np.load(argv[1]))
    bad = [k for k in sorted(set(kept) | set(now))
           if k not in kept or k not in now or kept[k].shape != now[k].shape
           or not np.array_equal(kept[k], now[k], equal_nan=True)]
    for k in bad:
        print(f"differs: {k}")
    print(f"{len(now) - len(bad)} of {len(now)} identical")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
