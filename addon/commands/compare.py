"""python -m addon compare: PSNR, SSIM, FLIP and missed-surface pixels of one image against another."""
from __future__ import annotations

import json
import math

from .common import UsageError


def add_parser(sub):
    c = sub.add_parser("compare", help="PSNR, SSIM, FLIP and missed-surface pixels of TEST against REF")
    c.add_argument("ref")
    c.add_argument("test")
    c.add_argument("--json", action="store_true", help="print the metrics as JSON")
    c.add_argument("--converged", metavar="FILE",
                   help="also measure REF and TEST against this converged image (render --converged) and give "
                        "the error TEST adds over REF")
    return c


def run(args) -> int:
    from ..core.imagefile import read_image
    from ..eval.metrics import compare
    ref = read_image(args.ref)
    test = read_image(args.test)
    if ref["rgb"].shape != test["rgb"].shape:
        raise UsageError(f"{args.test}: size {test['rgb'].shape[1]}x{test['rgb'].shape[0]} differs from "
                         f"{args.ref}: {ref['rgb'].shape[1]}x{ref['rgb'].shape[0]}")
    m = compare(ref["rgb"], test["rgb"], ref.get("Z"), test.get("Z"))
    conv = None
    if args.converged:
        from ..eval.metrics import display, flip, psnr, ssim
        c = read_image(args.converged)
        if c["rgb"].shape != ref["rgb"].shape:
            raise UsageError(f"--converged {args.converged}: size {c['rgb'].shape[1]}x{c['rgb'].shape[0]} differs "
                             f"from {args.ref}: {ref['rgb'].shape[1]}x{ref['rgb'].shape[0]}")
        a = display(c["rgb"])
        conv = {}
        for name, img in (("ref", ref), ("test", test)):
            b = display(img["rgb"])
            conv[name] = {"psnr": psnr(a, b), "ssim": ssim(a, b), "flip": flip(a, b)}
        conv["added_psnr_db"] = conv["ref"]["psnr"] - conv["test"]["psnr"]
        conv["added_flip"] = (conv["test"]["flip"] - conv["ref"]["flip"]) / max(conv["ref"]["flip"], 1e-12)
    if args.json:
        def clean(d):
            return {k: (clean(v) if isinstance(v, dict) else None if isinstance(v, float) and math.isinf(v) else v)
                    for k, v in d.items()}
        print(json.dumps(clean(m) | {"psnr_infinite": math.isinf(m["psnr"])}
                         | ({"converged": clean(conv)} if conv else {}), indent=2))
    else:
        psnr = "inf" if math.isinf(m["psnr"]) else f"{m['psnr']:.2f}"
        line = f"PSNR {psnr} dB  SSIM {m['ssim']:.5f}  FLIP {m['flip']:.6f}"
        if "missed_pixels" in m:
            line += f"  missed {m['missed_pixels']} px ({100 * m['missed_fraction']:.4f}%)"
        else:
            line += "  missed: n/a (needs EXR files with Z)"
        print(line)
        if conv:
            print(f"against {args.converged}: REF PSNR {conv['ref']['psnr']:.2f} dB FLIP {conv['ref']['flip']:.5f}, "
                  f"TEST PSNR {conv['test']['psnr']:.2f} dB FLIP {conv['test']['flip']:.5f}; TEST adds "
                  f"{conv['added_psnr_db']:+.2f} dB and {100 * conv['added_flip']:+.1f} % FLIP over REF")
    return 0
