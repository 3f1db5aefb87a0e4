"""``phongref check``: does an outside renderer's image implement the model?

The image (a linear EXR, or an sRGB-encoded 8- or 16-bit PNG) is compared
with phongref's reference for a setup: the stored Mitsuba render when the
image has the setup's own size, else a native render at the image's size.
The thresholds are those meant for an *independent* renderer
(:data:`phongref.compare.thresholds.INDEPENDENT`): they allow what two correct
renderers differ by (antialiasing, 8-bit quantisation), not only float
rounding.

Two measures are phongref's own:

- ``fail_percent_aa``: the share of pixels whose error exceeds the fail level
  *beyond the range of the reference's 3×3 neighbourhood*. A pixel on a
  silhouette may hold any mix of the object and what lies behind it,
  depending on where the renderer put its samples; a value that no nearby
  reference pixel comes close to is a model error;
- ``bias_percent``: the total light of each channel against the
  reference's. Antialiasing moves light between neighbouring pixels but does
  not change the total, while a wrong coefficient or intensity does.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from phongref.compare.metrics import Metrics, compute_metrics
from phongref.compare.thresholds import (
    AA_RADIUS,
    INDEPENDENT,
    INDEPENDENT_FAIL,
    INDEPENDENT_MIN_SIDE,
    Check,
    Judged,
    evaluate,
    format_number,
)
from phongref.errors import PhongrefError

__all__ = ["LoadedImage", "CheckMetrics", "CheckResult", "Reference", "Region", "read_image",
           "reference_for", "aa_error", "channel_bias", "measure", "block_size", "worst_region",
           "check_image", "format_text", "write_report", "MIN_SIDE"]

#: Smallest image side accepted (SSIM's 7×7 window and the region search need room).
MIN_SIDE = 16
#: Memory a check needs per pixel of the image (see _read_png).
CHECK_BYTES_PER_PIXEL = 800



# --------------------------------------------------------------------------
# Reading the image


@dataclass(frozen=True)
class LoadedImage:
    """An image read for checking, as linear RGB."""

    image: np.ndarray  # linear RGB float32 (H, W, 3)
    kind: str  # e.g. "EXR (linear)", "PNG 8-bit (sRGB)"
    display: bool  # True for a PNG: values were clamped to [0, 1] when written
    notes: tuple[str, ...] = ()


def read_image(path: str | Path) -> LoadedImage:
    """Read the image to check as linear RGB, with notes on what was done to it.

    Parameters
    ----------
    path
        An ``.exr`` (linear RGB, any float type; an alpha channel is dropped)
        or a ``.png`` (RGB or RGBA, 8 or 16 bits per channel, taken as
        sRGB-encoded whatever its gAMA/iCCP chunks say; alpha is dropped).
        Greyscale PNGs are refused: the setups are colour scenes.

    Raises
    ------
    PhongrefError
        One line naming the file: missing, unreadable, unsupported type,
        wrong channels, NaN/infinite or negative values, too small.
    """
    path = Path(path)
    if path.is_dir():
        raise PhongrefError(f"{path}: a directory, not an image file")
    if not path.exists():
        raise PhongrefError(f"{path}: no such image file")
    if not path.is_file():
        raise PhongrefError(f"{path}: not a regular file (a device, FIFO or socket); give an image file")
    suffix = path.suffix.lower()
    if suffix == ".exr":
        loaded = _read_exr(path)
    elif suffix == ".png":
        loaded = _read_png(path)
    else:
        raise PhongrefError(f"{path}: unsupported image type {suffix or '(none)'}; "
                            "give an .exr (linear) or a .png (sRGB)")
    h, w = loaded.image.shape[:2]
    if min(h, w) < MIN_SIDE:
        raise PhongrefError(f"{path}: {w}x{h} pixels is too small to check; "
                            f"render at least {MIN_SIDE} pixels on each side")
    return loaded


def _read_exr(path: Path) -> LoadedImage:
    import OpenEXR

    from phongref.image import read_exr, silenced_stderr
    from phongref.memory import require_memory
    from phongref.scene import MAX_SIZE

    # The size from the header first, as for PNGs: a small file may claim a huge image.
    try:
        with silenced_stderr(), OpenEXR.File(str(path), header_only=True) as f:
            lo, hi = f.header()["dataWindow"]
        width, height = int(hi[0] - lo[0] + 1), int(hi[1] - lo[1] + 1)
    except Exception:  # not an EXR at all: read_exr below says so in its own words
        width = height = 0
    if width > MAX_SIZE or height > MAX_SIZE:
        raise PhongrefError(f"{path}: {width}x{height} pixels; phongref checks images of at most "
                            f"{MAX_SIZE} pixels on each side")
    require_memory(width * height * CHECK_BYTES_PER_PIXEL, f"checking {path.name} ({width}x{height})")
    notes: list[str] = []
    try:
        image = read_exr(path)
    except PhongrefError as not_rgb:
        # read_exr takes RGB only: look at what the file holds instead.
        try:
            with silenced_stderr(), OpenEXR.File(str(path)) as f:
                channels = f.channels()
                if "RGB" in channels:  # RGB is there: read_exr's reason stands
                    raise not_rgb
                if "RGBA" in channels:
                    image = np.asarray(channels["RGBA"].pixels, dtype=np.float32)[..., :3]
                else:
                    image = None
                    names = ", ".join(sorted(channels)) or "none"
        except Exception:  # not an EXR at all: read_exr's message says so
            raise not_rgb from None
        if image is None:
            raise PhongrefError(f"{path}: the EXR holds channels {names}; "
                                "phongref check needs R, G and B") from None
        notes.append(f"{path.name}: alpha channel ignored (RGB compared as stored)")
    if image.ndim != 3 or image.shape[-1] != 3:
        raise PhongrefError(f"{path}: expected an RGB image, got an array of shape {image.shape}")
    bad = ~np.isfinite(image)
    if bad.any():
        i, j = np.argwhere(bad.any(axis=-1))[0]
        raise PhongrefError(f"{path}: {_pixels(bad)} NaN or infinite values "
                            f"(the first at row {i}, column {j})")
    neg = image < 0
    if neg.any():
        i, j = np.argwhere(neg.any(axis=-1))[0]
        raise PhongrefError(f"{path}: {_pixels(neg)} negative values "
                            f"(the first, {float(image[i, j].min()):.3g}, at row {i}, column {j}); "
                            "radiance cannot be negative")
    return LoadedImage(image, "EXR (linear)", display=False, notes=tuple(notes))


def _pixels(mask: np.ndarray) -> str:
    """"1 pixel holds" / "n pixels hold": how many pixels have a flagged channel."""
    n = int(mask.any(axis=-1).sum())
    return "1 pixel holds" if n == 1 else f"{n} pixels hold"


def _read_png(path: Path) -> LoadedImage:
    """An 8- or 16-bit RGB(A) or palette PNG, sRGB-decoded, through pypng.

    pypng reads the header before any pixel, so the size is checked (and the
    memory asked for) before a small file that claims a huge image is
    decoded. Pillow would hold 16-bit colour at 8 bits only.
    """
    import colour
    import png

    from phongref.memory import require_memory
    from phongref.scene import MAX_SIZE

    try:
        width, height, rows, info = png.Reader(filename=str(path)).asDirect()
    except Exception as exc:  # png.Error and its subclasses, OSError, zlib.error
        raise PhongrefError(f"{path}: not a readable PNG image ({exc})") from None
    if info.get("greyscale"):
        raise PhongrefError(f"{path}: a greyscale PNG; phongref check compares colour images "
                            "(write RGB, e.g. the grey value in all three channels)")
    if width > MAX_SIZE or height > MAX_SIZE:
        raise PhongrefError(f"{path}: {width}x{height} pixels; phongref checks images of at most "
                            f"{MAX_SIZE} pixels on each side")
    planes = int(info["planes"])
    # The whole check holds the image, the reference and the metrics' float64 maps:
    # about CHECK_BYTES_PER_PIXEL (peak RSS measured 560 bytes per pixel at 2048², start-up included).
    require_memory(width * height * CHECK_BYTES_PER_PIXEL, f"checking {path.name} ({width}x{height})")
    try:
        codes = np.vstack([np.asarray(row, dtype=np.uint16).reshape(1, width, planes) for row in rows])
    except Exception as exc:  # truncated or corrupt pixel data
        raise PhongrefError(f"{path}: not a readable PNG image ({exc})") from None
    notes: list[str] = []
    if planes == 4:
        codes = codes[..., :3]
        notes.append(f"{path.name}: alpha channel ignored (RGB compared as stored)")
    depth = int(info["bitdepth"])
    linear = colour.cctf_decoding(codes.astype(np.float64) / (2**depth - 1), function="sRGB")
    return LoadedImage(np.asarray(linear, dtype=np.float32), f"PNG {depth}-bit (sRGB)", display=True,
                       notes=tuple(notes))


# --------------------------------------------------------------------------
# The reference


@dataclass(frozen=True)
class Reference:
    """The image a check compares with, and where it came from."""

    image: np.ndarray
    kind: str  # "stored" (the stored Mitsuba render) or "native" (rendered now)
    description: str
    setup: str
    spp: int
    path: str | None = None
    notes: tuple[str, ...] = ()


def reference_for(against: str, width: int, height: int) -> Reference:
    """The reference for a setup name or scene file at ``width`` × ``height``.

    A built-in setup at its own size uses its stored Mitsuba render
    (``reference/images/NAME.exr``) when there is one; anything else is
    rendered natively at the image's size, with the scene's spp.
    """
    from phongref import references, setups
    from phongref.native import render

    name, scene = setups.resolve(against)
    r = scene.render
    notes: list[str] = []
    own_size = (width, height) == (r.width, r.height)
    if own_size and against in setups.names():
        path = references.image_path(name)
        if path.is_file():
            stored = references.load_reference_image(name)
            if stored.shape == (height, width, 3):
                return Reference(stored, "stored", f"the stored Mitsuba render {path} "
                                 f"({width}x{height}, {r.spp} spp)", name, r.spp, str(path))
            notes.append(f"the stored reference {path} is {stored.shape[1]}x{stored.shape[0]}, "
                         "not the setup's size: ignored")
        else:
            notes.append(f"no stored reference image {path}")
    elif not own_size:
        note = (f"the setup renders at {r.width}x{r.height}; the reference is rendered at the "
                f"image's {width}x{height}")
        if width * r.height != height * r.width:
            note += (" (another aspect ratio: the horizontal field of view is kept, so the "
                     "framing differs from the setup's)")
        notes.append(note)
    image = render(scene.with_render(width=width, height=height))
    return Reference(image, "native", f"phongref's native render of {name} at {width}x{height}, "
                     f"{r.spp} spp", name, r.spp, None, tuple(notes))


# --------------------------------------------------------------------------
# Measures


def aa_error(reference: np.ndarray, test: np.ndarray, radius: int = AA_RADIUS) -> np.ndarray:
    """Per-pixel error beyond the antialiasing allowance, ``(H, W)`` (largest channel).

    The distance of each test value from the interval ``[min, max]`` of the
    reference over the pixel's ``(2·radius + 1)²`` neighbourhood: zero where
    a nearby reference pixel holds that value (a silhouette or shadow edge
    sampled elsewhere), the plain error in flat regions.
    """
    ref = np.asarray(reference, dtype=np.float64)
    tst = np.asarray(test, dtype=np.float64)
    h, w = ref.shape[:2]
    side = 2 * radius + 1
    padded = np.pad(ref, ((radius, radius), (radius, radius), (0, 0)), mode="edge")
    lo, hi = ref.copy(), ref.copy()
    for i in range(side):  # in place: two image-sized buffers whatever the radius
        for j in range(side):
            np.minimum(lo, padded[i:i + h, j:j + w], out=lo)
            np.maximum(hi, padded[i:i + h, j:j + w], out=hi)
    return np.maximum(np.maximum(lo - tst, tst - hi), 0.0).max(axis=-1)


def channel_bias(reference: np.ndarray, test: np.ndarray) -> tuple[float, float, float]:
    """Total light of each channel against the reference's, in percent (signed).

    A channel that holds (almost) no light in the reference (under 0.1 % of
    the brightest channel's total) gives NaN: no ratio can be formed.
    """
    ref = np.asarray(reference, dtype=np.float64).reshape(-1, 3).sum(axis=0)
    tst = np.asarray(test, dtype=np.float64).reshape(-1, 3).sum(axis=0)
    out = []
    for r, t in zip(ref, tst, strict=True):
        if r > 1e-3 * ref.max() and r > 0:
            out.append(100.0 * (t / r - 1.0))
        else:
            out.append(math.nan)
    return (out[0], out[1], out[2])


@dataclass(frozen=True)
class CheckMetrics:
    """What ``phongref check`` measures; the attribute names are those of ``INDEPENDENT``."""

    fail_percent_aa: float
    fail_pixels_aa: int
    bias_percent: float  # max |channel bias|
    channel_bias: tuple[float, float, float]
    flip_mean: float
    ssim: float
    delta_e_mean: float
    raw: Metrics  # every metric of phongref.compare.metrics, before any allowance

    def as_dict(self) -> dict:
        return {"fail_percent_aa": self.fail_percent_aa, "fail_pixels_aa": self.fail_pixels_aa,
                "bias_percent": self.bias_percent, "channel_bias": list(self.channel_bias),
                "flip_mean": self.flip_mean, "ssim": self.ssim, "delta_e_mean": self.delta_e_mean,
                "raw": self.raw.as_dict()}


def measure(reference: np.ndarray, test: np.ndarray) -> tuple[CheckMetrics, np.ndarray, np.ndarray]:
    """The check's metrics, the error map beyond the allowance and the plain ``|Δ|`` map."""
    raw, maps = compute_metrics(reference, test, fail=INDEPENDENT_FAIL, hardfail=math.inf)
    err = aa_error(reference, test)
    over = int((err > INDEPENDENT_FAIL).sum())
    bias = channel_bias(reference, test)
    finite = [abs(b) for b in bias if not math.isnan(b)]
    if finite:
        worst = max(finite)
    else:  # a black reference: any light in the test is infinitely too much
        worst = 0.0 if float(np.asarray(test).max()) == 0 else math.inf
    metrics = CheckMetrics(
        fail_percent_aa=100.0 * over / err.size, fail_pixels_aa=over, bias_percent=worst,
        channel_bias=bias, flip_mean=raw.flip_mean, ssim=raw.ssim, delta_e_mean=raw.delta_e_mean,
        raw=raw)
    return metrics, err, maps.abs_diff


@dataclass(frozen=True)
class Region:
    """The square block of the image with the largest mean error."""

    top: int
    left: int
    size: int
    mean_error: float
    max_error: float
    fail_pixels: int  # pixels in the block over the fail level
    map: str  # which error map: "beyond_allowance" or "abs_diff"

    @property
    def rows(self) -> tuple[int, int]:
        """First and last row (inclusive)."""
        return self.top, self.top + self.size - 1

    @property
    def cols(self) -> tuple[int, int]:
        """First and last column (inclusive)."""
        return self.left, self.left + self.size - 1

    def describe(self) -> str:
        (r0, r1), (c0, c1) = self.rows, self.cols
        which = "error beyond the allowance" if self.map == "beyond_allowance" else "|difference|"
        return (f"rows {r0}-{r1}, columns {c0}-{c1} ({self.size}x{self.size} px): mean {which} "
                f"{format_number(self.mean_error)}, max {format_number(self.max_error)}, "
                f"{self.fail_pixels} pixels over {INDEPENDENT_FAIL:g}")

    def as_dict(self) -> dict:
        return {"rows": list(self.rows), "cols": list(self.cols), "size": self.size,
                "mean_error": self.mean_error, "max_error": self.max_error,
                "fail_pixels": self.fail_pixels, "map": self.map}


def block_size(height: int, width: int) -> int:
    """Side of the worst-region block: 1/8 of the smaller side, between 4 and 16 pixels."""
    return int(min(16, max(4, min(height, width) // 8)))


def worst_region(err: np.ndarray, abs_diff: np.ndarray, fail: float = INDEPENDENT_FAIL) -> Region:
    """The block (sliding, any position) with the largest mean error.

    The error beyond the antialiasing allowance decides; where it is zero
    everywhere (a passing image), the plain ``|Δ|`` map shows where the two
    differ most.
    """
    use_err = float(err.max()) > 0
    values = np.asarray(err if use_err else abs_diff, dtype=np.float64)
    h, w = values.shape
    b = block_size(h, w)
    # Window sums from an integral image: every b×b block at once.
    s = np.zeros((h + 1, w + 1))
    s[1:, 1:] = values.cumsum(axis=0).cumsum(axis=1)
    sums = s[b:, b:] - s[:-b, b:] - s[b:, :-b] + s[:-b, :-b]
    top, left = np.unravel_index(int(np.argmax(sums)), sums.shape)
    block = values[top:top + b, left:left + b]
    return Region(int(top), int(left), b, float(block.mean()), float(block.max()),
                  int((err[top:top + b, left:left + b] > fail).sum()),
                  "beyond_allowance" if use_err else "abs_diff")


# --------------------------------------------------------------------------
# The check


@dataclass
class CheckResult(Judged):
    """One image checked against one setup."""

    image_path: str
    against: str
    kind: str
    image: np.ndarray
    reference: Reference
    compared_reference: np.ndarray  # the reference as compared (clamped for a PNG)
    metrics: CheckMetrics
    checks: list[Check]
    region: Region
    err_map: np.ndarray
    abs_diff: np.ndarray
    notes: list[str] = field(default_factory=list)

    def as_dict(self) -> dict:
        h, w = self.image.shape[:2]
        ref = self.reference
        return {"image": self.image_path, "format": self.kind, "width": w, "height": h,
                "against": self.against, "setup": ref.setup, "passed": self.passed,
                "reference": {"kind": ref.kind, "description": ref.description, "path": ref.path,
                              "spp": ref.spp},
                "fail_level": INDEPENDENT_FAIL, "notes": list(self.notes),
                "checks": [c.as_dict() for c in self.checks], "metrics": self.metrics.as_dict(),
                "worst_region": self.region.as_dict()}


def check_image(image_path: str | Path, against: str) -> CheckResult:
    """Check an image against a setup name or scene file (see the module doc)."""
    loaded = read_image(image_path)
    h, w = loaded.image.shape[:2]
    ref = reference_for(against, w, h)
    notes = list(loaded.notes) + list(ref.notes)
    compared = ref.image
    if loaded.display and float(ref.image.max()) > 1:
        # A PNG cannot hold more than display white: compare like with like.
        compared = np.clip(ref.image, 0, 1)
        notes.append("a PNG holds display values: compared with the reference clamped to [0, 1] "
                     f"({100 * float((ref.image > 1).any(axis=-1).mean()):.1f} % of its pixels are "
                     "brighter than 1; write an EXR to check them)")
    if min(h, w) < INDEPENDENT_MIN_SIDE:
        notes.append(f"the image is smaller than {INDEPENDENT_MIN_SIDE} px on a side: antialiasing "
                     "differences approach the thresholds, a larger render says more")
    metrics, err, abs_diff = measure(compared, loaded.image)
    checks = evaluate(metrics, list(INDEPENDENT.values()))
    region = worst_region(err, abs_diff)
    return CheckResult(str(image_path), against, loaded.kind, loaded.image, ref, compared, metrics,
                       checks, region, err, abs_diff, notes)


def _pct(x: float) -> str:
    return "n/a" if math.isnan(x) else f"{x:+.2f} %"


def format_text(result: CheckResult) -> str:
    """The check as a user reads it on a terminal: verdict last."""
    h, w = result.image.shape[:2]
    m = result.metrics
    lines = [f"{result.image_path}: {w}x{h}, {result.kind}, against {result.against}",
             f"reference: {result.reference.description}"]
    lines += [f"note: {n}" for n in result.notes]
    width = max(len(c.threshold.metric) for c in result.checks)
    for c in result.checks:
        t = c.threshold
        status = "ok" if c.passed else "FAIL"
        lines.append(f"  {t.metric:<{width}}  {format_number(c.measured):>10}  {status:<4} "
                     f"(must be {t.op} {format_number(t.value)})")
        if not c.passed:
            lines.append(f"      why this threshold: {t.reason}")
    bias = ", ".join(f"{ch} {_pct(b)}" for ch, b in zip("RGB", m.channel_bias, strict=True))
    lines.append(f"total light against the reference: {bias}")
    raw = m.raw
    lines.append(f"before the allowance: {raw.fail_percent:.2f} % of pixels over "
                 f"{INDEPENDENT_FAIL:g}, mean |diff| {format_number(raw.mean_abs)}, max "
                 f"{format_number(raw.max_abs)} at row {raw.worst_pixel[0]}, column {raw.worst_pixel[1]}")
    lines.append(f"worst region: {result.region.describe()}")
    n_fail = len(result.failures)
    lines.append("PASS" if result.passed else f"FAIL ({n_fail} of {len(result.checks)} checks)")
    return "\n".join(lines)


# --------------------------------------------------------------------------
# The HTML page

_DIFF_CMAP = "inferno"


def write_report(result: CheckResult, out_dir: str | Path) -> Path:
    """Write ``out_dir/index.html``: both images, the error maps, the metrics, the worst region.

    The page is self-contained (images as files beside it) and put in place
    atomically by :func:`phongref.report.publish.publish`.
    """
    from phongref.image import write_png
    from phongref.report.publish import colourbar_css, environment_info, heatmap_png, publish, render_template

    h, w = result.image.shape[:2]
    region = result.region
    diff_max = float(result.abs_diff.max())
    err_max = max(float(result.err_map.max()), 2 * INDEPENDENT_FAIL)
    with publish(out_dir, kind="check") as (run_dir, write_page):
        write_png(run_dir / "image.png", result.image)
        write_png(run_dir / "reference.png", result.compared_reference)
        heatmap_png(run_dir / "diff.png", result.abs_diff, 0.0, diff_max or 1.0, _DIFF_CMAP)
        heatmap_png(run_dir / "beyond.png", result.err_map, 0.0, err_max, _DIFF_CMAP)
        rel = run_dir.name
        env = environment_info(None)
        html = render_template(
            "check.html.j2", r=result, width=w, height=h, env=env,
            images={"image": f"{rel}/image.png", "reference": f"{rel}/reference.png",
                    "diff": f"{rel}/diff.png", "beyond": f"{rel}/beyond.png"},
            box={"left": 100 * region.left / w, "top": 100 * region.top / h,
                 "width": 100 * region.size / w, "height": 100 * region.size / h},
            diff_max=diff_max, err_max=err_max, bar=colourbar_css(_DIFF_CMAP),
            fail_level=INDEPENDENT_FAIL,
            channel_bias=[(ch, _pct(b)) for ch, b in zip("RGB", result.metrics.channel_bias, strict=True)])
        write_page(html)
    return Path(out_dir) / "index.html"
