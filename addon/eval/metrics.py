"""Image metrics against a ground truth: PSNR, SSIM, FLIP, missed-surface pixels, depth error.

PSNR, SSIM and FLIP are computed on display-encoded (sRGB) RGB in [0, 1], as the frames
are seen. FLIP's evaluator misreads RGBA and calls sys.exit on bad arguments, so its
inputs are validated here first and a wrong input raises MetricError instead.
"""
from __future__ import annotations

import math

import numpy as np

from ..core.errors import SDFError
from ..core.constants import NO_HIT_DEPTH
from ..core.imagefile import srgb_encode

NO_HIT = 0.5 * NO_HIT_DEPTH   # depths at or above this are "nothing hit" (as Frame.hit)
MISSED_DEPTH_FRACTION = 0.01


class MetricError(SDFError):
    pass


def display(linear_rgb: np.ndarray) -> np.ndarray:
    """Linear RGB (H, W, >=3) -> display-encoded float32 (H, W, 3) in [0, 1], C-contiguous."""
    return np.ascontiguousarray(srgb_encode(np.asarray(linear_rgb)[..., :3]), dtype=np.float32)


def _check_pair(ref: np.ndarray, test: np.ndarray, what: str):
    if ref.shape != test.shape:
        raise MetricError(f"{what}: images differ in size: {ref.shape[1]}x{ref.shape[0]} "
                          f"vs {test.shape[1]}x{test.shape[0]}")
    for name, img in (("reference", ref), ("test image", test)):
        bad = int(np.count_nonzero(~np.isfinite(img)))
        if bad:
            raise MetricError(f"{what}: the {name} has {bad} values that are not finite (NaN or infinity)")


def psnr(ref: np.ndarray, test: np.ndarray) -> float:
    """PSNR in dB of display-encoded images; identical images give infinity."""
    _check_pair(ref, test, "PSNR")
    mse = float(np.mean((ref.astype(np.float64) - test.astype(np.float64)) ** 2))
    if mse == 0.0:
        return math.inf
    try:
        from skimage.metrics import peak_signal_noise_ratio
    except ImportError:          # inside Blender, where scikit-image is not bundled: the same formula
        return 10.0 * math.log10(1.0 / mse)
    return float(peak_signal_noise_ratio(ref, test, data_range=1.0))


def ssim(ref: np.ndarray, test: np.ndarray) -> float:
    _check_pair(ref, test, "SSIM")
    from skimage.metrics import structural_similarity
    side = min(ref.shape[0], ref.shape[1])
    win = min(7, side if side % 2 == 1 else side - 1)
    if win < 3:
        raise MetricError(f"SSIM: images of {ref.shape[1]}x{ref.shape[0]} are too small (3x3 at least)")
    return float(structural_similarity(ref, test, data_range=1.0, channel_axis=-1, win_size=win))


def validate_flip_input(img, name: str) -> np.ndarray:
    if not isinstance(img, np.ndarray):
        raise MetricError(f"FLIP: {name} must be a numpy array, got {type(img).__name__}")
    if img.ndim != 3 or img.shape[2] != 3:
        raise MetricError(f"FLIP: {name} must be H x W x 3 RGB, got shape {img.shape}")
    if img.dtype != np.float32:
        raise MetricError(f"FLIP: {name} must be float32, got {img.dtype}")
    if not img.flags["C_CONTIGUOUS"]:
        raise MetricError(f"FLIP: {name} must be C-contiguous")
    if not np.isfinite(img).all():
        raise MetricError(f"FLIP: {name} holds NaN or infinite values")
    if img.size and (img.min() < 0.0 or img.max() > 1.0):
        raise MetricError(f"FLIP: {name} must lie in [0, 1] (display-encoded), "
                          f"got [{img.min():.3g}, {img.max():.3g}]")
    return img


def flip(ref: np.ndarray, test: np.ndarray, with_map: bool = False):
    """Mean LDR-FLIP (and optionally the per-pixel error map, HxW, without colour map)."""
    validate_flip_input(ref, "reference")
    validate_flip_input(test, "test")
    _check_pair(ref, test, "FLIP")
    if min(ref.shape[:2]) < 2:
        raise MetricError("FLIP: images must be at least 2x2")
    import flip_evaluator
    err_map, mean, _params = flip_evaluator.evaluate(ref, test, "LDR", applyMagma=False)
    err_map = np.asarray(err_map, dtype=np.float32)
    if err_map.ndim == 3:
        err_map = err_map[..., 0]
    return (float(mean), err_map) if with_map else float(mean)


def flip_error_image(ref: np.ndarray, test: np.ndarray) -> np.ndarray:
    """FLIP's per-pixel error in the evaluator's own magma colour map: (H, W, 3) display-encoded."""
    validate_flip_input(ref, "reference")
    validate_flip_input(test, "test")
    _check_pair(ref, test, "FLIP")
    import flip_evaluator
    img, _mean, _params = flip_evaluator.evaluate(ref, test, "LDR", applyMagma=True, computeMeanError=False)
    return np.clip(np.asarray(img, dtype=np.float32)[..., :3], 0.0, 1.0)


def missed_surface(ref_depth: np.ndarray, test_depth: np.ndarray, fraction: float = MISSED_DEPTH_FRACTION,
                   ref_limited: np.ndarray | None = None) -> np.ndarray:
    """Pixels where the ground truth hits and the test misses, or hits at a depth off by > fraction.

    `ref_limited` (the ground truth's samples that ended at its step limit, Frame.step_limit) leaves
    out the pixels where the ground truth itself did not converge: at a grazing angle plain sphere
    tracing creeps towards a plane geometrically and stops at its step limit short of it (9 % short
    on median on the horizon of studies/grazing_horizon.py's scene), so a method that gets closer to
    the plane there is not a miss."""
    _check_pair(ref_depth, test_depth, "missed-surface")
    ref_hit = ref_depth < NO_HIT
    if ref_limited is not None:
        ref_hit = ref_hit & ~(np.asarray(ref_limited) > 0)
    test_hit = test_depth < NO_HIT
    off = np.abs(test_depth.astype(np.float64) - ref_depth) > fraction * np.abs(ref_depth.astype(np.float64))
    return ref_hit & (~test_hit | off)


def depth_error(ref_depth: np.ndarray, test_depth: np.ndarray) -> dict:
    both = (ref_depth < NO_HIT) & (test_depth < NO_HIT)
    if not both.any():
        return {"max_rel": 0.0, "mean_rel": 0.0, "median_rel": 0.0}
    rel = np.abs(test_depth[both].astype(np.float64) - ref_depth[both]) / np.maximum(np.abs(ref_depth[both]), 1e-12)
    return {"max_rel": float(rel.max()), "mean_rel": float(rel.mean()), "median_rel": float(np.median(rel))}


def compare(ref_rgb: np.ndarray, test_rgb: np.ndarray, ref_depth=None, test_depth=None, ref_limited=None) -> dict:
    """All metrics of the contract for linear RGB images (and depths where both are given)."""
    a, b = display(ref_rgb), display(test_rgb)
    _check_pair(a, b, "compare")
    out = {"psnr": psnr(a, b), "ssim": ssim(a, b), "flip": flip(a, b)}
    if ref_depth is not None and test_depth is not None:
        missed = missed_surface(ref_depth, test_depth, ref_limited=ref_limited)
        out["missed_pixels"] = int(missed.sum())
        out["missed_fraction"] = float(missed.mean())
        out.update({f"depth_{k}": v for k, v in depth_error(ref_depth, test_depth).items()})
    return out


def compare_frames(ref, test) -> dict:
    return compare(ref.rgba, test.rgba, ref.depth, test.depth, ref_limited=getattr(ref, "step_limit", None))
