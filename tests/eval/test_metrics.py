"""Metrics on known pairs, and FLIP's inputs guarded so the evaluator never exits the process."""
import math

import numpy as np
import pytest

from addon.core.imagefile import srgb_decode
from addon.eval import metrics
from addon.eval.metrics import MetricError


def _img(seed=0, shape=(48, 64)):
    rng = np.random.default_rng(seed)
    base = np.linspace(0, 1, shape[1])[None, :, None] * np.ones((shape[0], 1, 3))
    return np.clip(base + 0.1 * rng.normal(size=(*shape, 3)), 0, 1).astype(np.float32)


def test_identical_images():
    a = _img()
    lin = srgb_decode(a)
    m = metrics.compare(lin, lin)
    assert math.isinf(m["psnr"]) and m["ssim"] == pytest.approx(1.0) and m["flip"] == pytest.approx(0.0, abs=1e-7)


def test_known_noise_gives_expected_psnr():
    a = np.full((64, 64, 3), 0.5, dtype=np.float32)
    noise = np.where(np.random.default_rng(1).random((64, 64, 3)) < 0.5, -0.01, 0.01).astype(np.float32)
    b = a + noise                                   # MSE = 1e-4 exactly -> 40 dB
    assert metrics.psnr(a, b) == pytest.approx(40.0, abs=1e-3)


def test_shifted_image_is_worse_than_a_tiny_change():
    a = _img(3)
    shifted = np.ascontiguousarray(np.roll(a, 3, axis=1))
    tiny = np.clip(a + 1e-3, 0, 1).astype(np.float32)
    assert metrics.psnr(a, shifted) < metrics.psnr(a, tiny)
    assert metrics.ssim(a, shifted) < metrics.ssim(a, tiny)
    assert metrics.flip(a, shifted) > metrics.flip(a, tiny) > 0


@pytest.mark.parametrize("bad, msg", [
    (np.zeros((8, 8, 4), np.float32), "H x W x 3"),
    (np.zeros((8, 8, 3), np.float64), "float32"),
    (np.asfortranarray(np.zeros((8, 8, 3), np.float32)), "C-contiguous"),
    (np.full((8, 8, 3), 1.5, np.float32), r"\[0, 1\]"),
    (np.full((8, 8, 3), np.nan, np.float32), "NaN"),
    ([[0.0]], "numpy array"),
])
def test_flip_refuses_bad_input_with_an_error(bad, msg):
    good = np.zeros((8, 8, 3), np.float32)
    with pytest.raises(MetricError, match=msg):
        metrics.flip(good, bad)


def test_flip_size_mismatch():
    with pytest.raises(MetricError, match="differ in size"):
        metrics.flip(np.zeros((8, 8, 3), np.float32), np.zeros((8, 9, 3), np.float32))


def test_missed_surface_pixels():
    ref = np.array([[1.0, 2.0, 1e10, 4.0]])
    test = np.array([[1.0, 1e10, 1e10, 4.2]])
    assert metrics.missed_surface(ref, test).tolist() == [[False, True, False, True]]


def test_depth_error_and_missed_surface_on_known_depths():
    from addon.eval.metrics import NO_HIT, depth_error, missed_surface
    ref = np.array([[1.0, 2.0, 4.0, NO_HIT]], np.float32)
    test = np.array([[1.0, 2.015, NO_HIT, 3.0]], np.float32)       # exact, 0.75 % off, missed, extra hit
    e = depth_error(ref, test)
    assert e["max_rel"] == pytest.approx(0.0075, rel=1e-4) and e["median_rel"] == pytest.approx(0.00375, rel=1e-3)
    assert missed_surface(ref, test).tolist() == [[False, False, True, False]]
    assert missed_surface(ref, test, fraction=0.005).tolist() == [[False, True, True, False]]


def test_a_pixel_where_the_ground_truth_stopped_at_its_step_limit_is_no_miss():
    """Issue 24, item 7: just below a grazing horizon plain sphere tracing creeps towards the plane
    and stops at its step limit short of it; a method that gets closer is not a miss there."""
    import numpy as np

    from addon.eval.metrics import missed_surface
    ref = np.array([[55.0, 10.0, 1e10]], np.float32)
    test = np.array([[74.0, 12.0, 1e10]], np.float32)        # nearer the plane's 78 m; a real miss at 10 m
    limited = np.array([[1, 0, 0]])
    assert missed_surface(ref, test).tolist() == [[True, True, False]]
    assert missed_surface(ref, test, ref_limited=limited).tolist() == [[False, True, False]]
