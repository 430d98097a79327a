"""EXR and PNG files through OpenImageIO, written to a temporary file and renamed.

EXR holds the contract's channels R G B A (linear) Z (camera depth, 1e10 where nothing
was hit) and steps, as 32-bit float. PNG holds display-encoded (sRGB) RGBA, 8 bits.
Arrays here are bottom row first, as Blender images and GL read-back are; files are top
row first, so rows are flipped on the way in and out. OpenImageIO is imported lazily.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .errors import OutputError, SDFError
from .fileio import atomic_write, quiet_stderr

EXR_CHANNELS = ("R", "G", "B", "A", "Z", "steps")


def _oiio():
    try:
        import OpenImageIO as oiio
    except ImportError as e:
        raise SDFError(f"OpenImageIO is not importable ({e}): in Blender, install the extension's zip for "
                       f"this platform; from the source tree, run `make venv`") from None
    return oiio


def srgb_encode(linear: np.ndarray) -> np.ndarray:
    """Linear -> sRGB display encoding of values clipped to [0, 1] (Blender's Standard view)."""
    x = np.clip(np.nan_to_num(linear, nan=0.0, posinf=1.0, neginf=0.0), 0.0, 1.0)
    return np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.power(x, 1.0 / 2.4) - 0.055)


def srgb_decode(encoded: np.ndarray) -> np.ndarray:
    x = np.clip(encoded, 0.0, 1.0)
    return np.where(x <= 0.04045, x / 12.92, np.power((x + 0.055) / 1.055, 2.4))


def _write(path: Path, pixels: np.ndarray, channel_names, fmt: str) -> None:
    oiio = _oiio()
    pixels = np.ascontiguousarray(pixels)  # (H, W, C) C-contiguous: a 2-D array is garbled by write_image
    h, w, c = pixels.shape
    spec = oiio.ImageSpec(w, h, c, fmt)
    spec.channelnames = tuple(channel_names)
    png = path.suffix.lower() == ".png"
    if path.suffix.lower() == ".exr":
        spec.attribute("compression", "zip")
    if png:
        # the colour is not premultiplied: without this OpenImageIO divides it by alpha on the way out
        spec.attribute("oiio:UnassociatedAlpha", 1)

    def write(tmp: Path):
        out = oiio.ImageOutput.create(str(tmp))
        if out is None:
            raise OutputError(f"{path}: OpenImageIO cannot write this format: {oiio.geterror()}")
        try:
            if not out.open(str(tmp), spec):
                raise OutputError(f"{path}: cannot open for writing: {_first_line(out.geterror())}")
            if not out.write_image(pixels):
                raise OutputError(f"{path}: cannot write: {_first_line(out.geterror())}")
        finally:
            closed = out.close()
        if closed is False:
            raise OutputError(f"{path}: cannot write: {_first_line(out.geterror())}")

    def verify(tmp: Path):
        # OpenImageIO reports success when its last flush hits a full disk: read the file back, whole
        config = oiio.ImageSpec()
        if png:
            config.attribute("oiio:UnassociatedAlpha", 1)
        with quiet_stderr():                 # libpng prints its own error lines
            inp = oiio.ImageInput.open(str(tmp), config)
            if inp is None:
                raise ValueError(f"it does not read back ({_first_line(oiio.geterror()) or 'unreadable'})")
            try:
                back = inp.read_image(oiio.UINT8 if fmt == "uint8" else oiio.FLOAT)
                err = inp.geterror()
            finally:
                inp.close()
        if back is None:
            raise ValueError(f"it does not read back whole ({_first_line(err) or 'truncated'})")
        back = np.asarray(back).reshape(h, w, c)
        if not np.array_equal(back, pixels.astype(back.dtype), equal_nan=back.dtype.kind == "f"):
            raise ValueError("it reads back different from what was written")

    atomic_write(path, write, verify=verify)


def _first_line(text: str) -> str:
    lines = [ln for ln in str(text or "").strip().splitlines() if ln.strip()]
    return lines[0] if lines else ""


def write_exr(path, rgba: np.ndarray, depth: np.ndarray, steps: np.ndarray) -> Path:
    path = Path(path)
    h, w = depth.shape
    stack = np.empty((h, w, 6), dtype=np.float32)
    stack[..., :4] = rgba
    stack[..., 4] = depth
    stack[..., 5] = steps
    _write(path, stack[::-1], EXR_CHANNELS, "float")
    return path


def write_png(path, rgba: np.ndarray) -> Path:
    path = Path(path)
    enc = srgb_encode(rgba[..., :3])
    alpha = np.clip(rgba[..., 3:4], 0.0, 1.0)
    pixels = np.concatenate([enc, alpha], axis=-1)[::-1]
    _write(path, np.round(pixels * 255.0).astype(np.uint8), ("R", "G", "B", "A"), "uint8")
    return path


def write_image(path, rgba: np.ndarray) -> Path:
    """Any image (an error map, a heat map): PNG display-encoded, EXR linear RGBA."""
    path = Path(path)
    if path.suffix.lower() == ".png":
        return write_png(path, rgba)
    _write(path, np.ascontiguousarray(rgba[::-1], dtype=np.float32), ("R", "G", "B", "A")[:rgba.shape[2]], "float")
    return path


def write_frame(path, frame) -> Path:
    path = Path(path)
    ext = path.suffix.lower()
    if ext == ".exr":
        return write_exr(path, frame.rgba, frame.depth, frame.steps)
    if ext == ".png":
        return write_png(path, frame.rgba)
    raise OutputError(f"{path}: unsupported output format '{ext}'; use .exr or .png")


def read_image(path) -> dict[str, np.ndarray]:
    """Channels of an image file, bottom row first: 'rgb' (linear), 'alpha', and 'Z'/'steps' if present."""
    oiio = _oiio()
    path = Path(path)
    if not path.is_file():
        raise SDFError(f"{path}: no such file")
    config = oiio.ImageSpec()
    config.attribute("oiio:UnassociatedAlpha", 1)  # PNG colour as stored, not divided by alpha
    with quiet_stderr():                     # libpng prints its own error lines
        inp = oiio.ImageInput.open(str(path), config)
        if inp is None:
            raise SDFError(f"{path}: cannot read as an image: {oiio.geterror().strip() or 'unknown format'}")
        try:
            spec = inp.spec()
            data = inp.read_image(oiio.FLOAT)
            err = inp.geterror()
        finally:
            inp.close()
    if data is None or err:
        raise SDFError(f"{path}: cannot decode: {_first_line(err) or 'the file is damaged or cut short'}")
    data = np.asarray(data, dtype=np.float32).reshape(spec.height, spec.width, spec.nchannels)[::-1]
    names = list(spec.channelnames)
    out: dict[str, np.ndarray] = {}

    def chan(n):
        return data[..., names.index(n)] if n in names else None

    rgb = [chan(n) for n in ("R", "G", "B")]
    if any(c is None for c in rgb):
        if spec.nchannels in (1, 2):
            rgb = [data[..., 0]] * 3
        else:
            rgb = [data[..., i] for i in range(3)]
    rgb = np.stack(rgb, axis=-1)
    if path.suffix.lower() != ".exr":
        rgb = srgb_decode(rgb)
    out["rgb"] = np.ascontiguousarray(rgb)
    a = chan("A")
    out["alpha"] = a if a is not None else np.ones(rgb.shape[:2], np.float32)
    for n in ("Z", "steps"):
        c = chan(n)
        if c is not None:
            out[n] = np.ascontiguousarray(c)
    return out
