"""The one table of pass/fail thresholds, each with its reason.

A comparison passes when every check holds. Defaults apply to every setup;
``OVERRIDES`` loosens (or tightens) single metrics for named comparisons and
says why.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from decimal import ROUND_CEILING, ROUND_FLOOR, Decimal

import numpy as np

from phongref.compare.metrics import Metrics
from phongref.scene import is_texture

__all__ = ["Threshold", "Check", "Judged", "DEFAULTS", "OVERRIDES", "SCENE_OVERRIDES", "scene_traits",
           "IDIFF_FAIL", "thresholds_for", "TIE_BOUND", "LABEL_CHECKS",
           "evaluate", "INDEPENDENT_FAIL", "AA_RADIUS", "INDEPENDENT", "INDEPENDENT_MIN_SIDE",
           "HALF_ROUNDING", "povray_thresholds"]

#: idiff's per-pixel ``-fail`` level (linear, largest channel): a pixel over it
#: counts towards ``fail_percent``.
IDIFF_FAIL = 1e-5


@dataclass(frozen=True)
class Threshold:
    """``metric op value``, e.g. ``ssim >= 0.9999``, with the reason for the value."""

    metric: str
    op: str  # "<=" or ">="
    value: float
    reason: str

    def holds(self, measured: float) -> bool:
        if math.isnan(measured):
            return False
        return measured <= self.value if self.op == "<=" else measured >= self.value


@dataclass(frozen=True)
class Check:
    """One metric's measured value next to its threshold."""

    threshold: Threshold
    measured: float
    passed: bool

    @property
    def would_pass_at(self) -> float:
        """The tightest threshold, in the digits a report prints, that this measurement passes.

        The measured value as :func:`format_number` writes it, rounded
        outward (up for ``<=``, down for ``>=``) where plain rounding would
        print a value that still fails: PSNR 39.99999999999999 passes at
        ``>= 39.9999``, not at the ``>= 40`` that 6-digit rounding shows.
        """
        return _round_outward(self.measured, self.threshold.op)

    def describe(self) -> str:
        t = self.threshold
        status = "ok" if self.passed else "FAILS"
        text = f"{t.metric} {format_number(self.measured)} {status} {t.op} {format_number(t.value)}"
        if not self.passed:
            text += f" (would pass at {t.op} {format_number(self.would_pass_at)})"
        return text

    def as_dict(self) -> dict:
        return {"metric": self.threshold.metric, "op": self.threshold.op,
                "threshold": self.threshold.value, "measured": self.measured,
                "passed": self.passed, "would_pass_at": self.would_pass_at,
                "reason": self.threshold.reason}


class Judged:
    """Anything judged by a list of ``checks``: it passes when every check holds."""

    checks: list[Check]

    @property
    def passed(self) -> bool:
        """Whether every check holds."""
        return all(c.passed for c in self.checks)

    @property
    def failures(self) -> list[Check]:
        """The checks that do not hold."""
        return [c for c in self.checks if not c.passed]


def format_number(x: float) -> str:
    """A number as a report shows it: 6 significant digits, or scientific when tiny."""
    x = float(x)
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    if x == 0 or 1e-3 <= abs(x) < 1e4:
        return f"{x:.6g}"
    return f"{x:.3e}"


def _round_outward(x: float, op: str) -> float:
    """``x`` in :func:`format_number`'s digits, rounded so that ``x op result`` holds."""
    x = float(x)
    printed = float(format_number(x))
    if not math.isfinite(x) or (printed >= x if op == "<=" else printed <= x):
        return printed if math.isfinite(x) else x
    digits = 6 if 1e-3 <= abs(x) < 1e4 else 4  # the two forms of format_number
    quantum = Decimal(1).scaleb(math.floor(math.log10(abs(x))) - digits + 1)
    rounding = ROUND_CEILING if op == "<=" else ROUND_FLOOR
    return float(Decimal(x).quantize(quantum, rounding=rounding))


_SAME_RAYS = ("both renderers trace the same rays in float32, so only rounding differs "
              "(measured: ~1e-6 of the maximum)")

DEFAULTS: dict[str, Threshold] = {t.metric: t for t in (
    Threshold("max_rel", "<=", 1e-5, f"max |native - reference| over the reference maximum: {_SAME_RAYS}"),
    Threshold("fail_percent", "<=", 0.1,
              f"share of pixels whose linear error exceeds idiff's fail level {IDIFF_FAIL:g} "
              "(~170 float32 ulps of 1); a few may, at float32 shadow or silhouette edges"),
    Threshold("max_abs", "<=", 1e-3,
              "idiff's hardfail: no pixel may be off by 1e-3 (a quarter of an 8-bit step); "
              "one such pixel is a modelling bug, not rounding"),
    Threshold("ssim", ">=", 0.9999, "display images identical to 8-bit precision give SSIM 1"),
    Threshold("psnr", ">=", 80.0, "float32 rounding alone gives PSNR > 100 dB on linear values"),
    Threshold("delta_e_mean", "<=", 0.01, "ΔE2000 of 1 is just noticeable; rounding is far below"),
    Threshold("delta_e_p99", "<=", 0.05, "no visible colour error even in the worst percent of pixels"),
    Threshold("flip_mean", "<=", 1e-3, "FLIP predicts no visible difference when flipping the two"),
)}

#: Per-comparison overrides: name → {metric: (value, reason)}.
OVERRIDES: dict[str, dict[str, tuple[float, str]]] = {
    # The highlight (R·V)^200 amplifies float32 rounding of R·V 200 times.
    **{f"specular_n{n:g}_ks{ks:g}": {"max_rel": (4e-5, "(R·V)^200 amplifies the float32 rounding "
                                                 "of R·V 200 times (measured 1.4e-5 at ks = 0.5)")}
       for n in (200,) for ks in (0.1, 0.25, 0.5)},
}


#: Loosened metrics for any comparison whose scene has a property, by property (see scene_traits).
SCENE_OVERRIDES: dict[str, dict[str, tuple[float, str]]] = {
    # Mitsuba's mesh_attribute texture forms each hit's barycentrics again from si.p, by least
    # squares in float32; the native ones are formed in float64.
    "gouraud": {"max_rel": (1.5e-4, "a Gouraud-shaded mesh: Mitsuba's mesh_attribute recomputes the "
                                    "barycentrics from the hit point in float32 (measured up to 9e-5 of "
                                    "the maximum from a float64 evaluation; the native renderer 6e-6)")},
    # A texture on a mesh is looked up at a uv interpolated with Mitsuba's float32 barycentrics
    # (Embree's, up to ~6e-5 off where a triangle projects small); the texture's gradient scales that.
    # Blinn's perturbation grows without bound where a parameterization degenerates (a sphere's
    # poles, dp_du → 0): Mitsuba's float32 tangents there against the native float64 ones.
    # Mitsuba forms a bumped normal from float32 tangents and gradients; a steep bump amplifies them.
    "bumped": {"max_rel": (1e-4, "a bump-mapped surface: Mitsuba forms the perturbed normal from float32 "
                                 "tangents and height gradients (measured 1.1e-5 on a strongly bumped "
                                 "rectangle)")},
    "bumped_sphere": {"max_rel": (1e-3, "a bump-mapped sphere: Blinn's perturbation grows where the "
                                        "sphere's parameterization degenerates at its poles, and Mitsuba "
                                        "forms the tangents in float32 (measured up to 2.1e-4 of the "
                                        "maximum next to the +z pole)"),
                      "fail_percent": (1.0, "a bump-mapped sphere: the pixels around its poles differ by "
                                            "more than 1e-5 (measured 0.11 % of them at 128x96, 1 spp)")},
    "whitted": {"fail_percent": (1.0, "Whitted ray tracing: the pixels of label flips (up to 0.22 % of the "
                                      "samples through glass, ties of rounding) and of ill-conditioned "
                                      "samples pass idiff's 1e-5 fail level")},
    "textured_mesh": {"max_rel": (1e-4, "a textured mesh: Mitsuba interpolates its uvs with float32 "
                                        "barycentrics, and the texture's gradient amplifies their error "
                                        "(measured 1.5e-5 of the maximum on the wood teapot)")},
}


#: Per texel per unit of uv, how much of max_rel a bitmap's slope may turn the renderers' float32
#: uv difference (~1e-7) into: measured 3.3e-5 at 256, 4e-5 at 640, 3.7e-4 at 6 400 and 4.9e-3 at
#: 64 000 texels per unit (wood.png on a rectangle); allowed 3e-7 per texel per unit (3× that on a
#: mesh), never below the defaults.
BITMAP_RATE_MAX_REL = 3e-7


#: A procedural height of frequency f (cycles per unit of uv) counts as a bitmap of this many times
#: f texels per unit: measured with a hostile user's scenes, noise at f = 64 differed by 1.7e-4 to
#: 2.4e-4 of the max and a sine at 256 by up to 2.3e-3 (float32 phase times the height's slope).
PROCEDURAL_TEXELS_PER_CYCLE = 32


#: Per unit of the specular exponent n, how much of max_rel (R·V)^n may turn float32 rounding into:
#: measured 3.4e-4 of the maximum at n = 1425 (tinyraytracer's mirror, ks = 16) at 128x96 and 6.3e-4
#: at 64x48; on phong with a dim diffuse term (kd = 0.02, ks = 1: the highlight is the maximum), a
#: sweep measured about 2.2e-7·n (4.7e-6 at n = 20, 1.06e-5 at 50, 9.0e-5 at 1000). Applied wherever
#: it exceeds the default max_rel (n > 16.7); EXPONENT_RULE_FROM can start it later.
EXPONENT_MAX_REL = 6e-7
EXPONENT_RULE_FROM = 0.0


def specular_exponent(scene) -> float:
    """The largest Phong exponent n of the scene's materials that have a specular term."""
    return max((m.n for m in scene.materials.values()
                if not (isinstance(m.ks, int | float) and m.ks == 0)), default=0.0)


def bitmap_rate(scene) -> float:
    """The finest bitmap of a scene's materials: texels per unit of uv, ``max(scale_u·W, scale_v·H)``.

    A procedural bump height counts as :data:`PROCEDURAL_TEXELS_PER_CYCLE` texels per cycle.
    """
    from phongref.scene import Bitmap, ProceduralHeight

    maps = [t for m in scene.materials.values() for t in m.textures.values() if isinstance(t, Bitmap)]
    maps += [m.bump.height for m in scene.materials.values()
             if m.bump is not None and isinstance(m.bump.height, Bitmap)]
    maps += [m.normal_map for m in scene.materials.values() if m.normal_map is not None]
    rates = [max(t.scale[0] * t.data.shape[1], t.scale[1] * t.data.shape[0]) for t in maps]
    rates += [PROCEDURAL_TEXELS_PER_CYCLE * max(m.bump.height.frequency) for m in scene.materials.values()
              if m.bump is not None and isinstance(m.bump.height, ProceduralHeight)]
    return max(rates, default=0.0)


def scene_traits(scene) -> set[str]:
    """The properties of ``scene`` that :data:`SCENE_OVERRIDES` knows (``"gouraud"``, ``"textured_mesh"``)."""
    from phongref.scene import MeshObject

    meshes = [o for o in scene.objects if isinstance(o, MeshObject)]
    traits = set()
    if any(o.shading == "gouraud" for o in meshes):
        traits.add("gouraud")
    if any(scene.materials[o.material].textures for o in meshes):
        traits.add("textured_mesh")
    if any(scene.materials[o.material].perturbed for o in scene.objects):
        traits.add("bumped")
    if any(o.type == "sphere" and scene.materials[o.material].bump is not None for o in scene.objects):
        traits.add("bumped_sphere")
    if scene.render.integrator == "whitted":
        traits.add("whitted")
    return traits


#: A flip (labels differ) is a *tie* of rounding when the margin of its differing label — how far the
#: native sample lies from the boundary that decides it, in units of the first-order bound on both
#: renderers' float32 rounding of the deciding quantity (phongref.native.margins, which derives each
#: bound) — is at most this: a safety factor of 2 over the first-order bound. Measured: the largest
#: margin of any tie over every setup at its own size and at 97x61, 9 spp, random sizes and a pole-on
#: flat uv sphere is 0.027 (teapot at 97x73, 9 spp, where Mitsuba slips through its seams).
TIE_BOUND = 2.0

#: Share of a Whitted render's samples that may be ties explained only below the camera hit.
WHITTED_TREE_TIE_SHARE = 5e-3


def tree_tie_threshold(samples: int) -> Threshold:
    """At most :data:`WHITTED_TREE_TIE_SHARE` of ``samples`` (rounded up) may be Whitted ties
    explained only by a node below the camera hit."""
    allowed = max(1, math.ceil(WHITTED_TREE_TIE_SHARE * samples))
    return Threshold(
        "tree_ties", "<=", allowed,
        f"Whitted flips whose ray trees differ only below the camera hit are ties by the smallest margin "
        f"of any node of the native tree; a reflected or refracted ray inherits its parent's uncertainty, "
        f"amplified at each curved bounce, so deep in glass nearly every node is within the bound and the "
        f"margin alone would excuse a wrong refraction (tests/mutants.py: refract_tir flips 15 % of "
        f"whitted_tir's samples, all ties): they must also be rare, at most {WHITTED_TREE_TIE_SHARE:g} of "
        f"the {samples} samples (measured up to 0.22 % through a glass teapot)")


#: The checks of a label-aware comparison, on top of :data:`DEFAULTS` (which
#: then see the native image with every edge sample and edge flip taken from
#: the reference, so that they judge the interior samples; see
#: :func:`phongref.compare.edge_flips`).
LABEL_CHECKS: dict[str, Threshold] = {t.metric: t for t in (
    Threshold("unexplained_flips", "<=", 0,
              "a sample whose labels (object hit, triangle or texel cell, lights seen) differ between the "
              "renderers is a tie of float32 rounding only if the native sample lies within "
              f"{TIE_BOUND:g} rounding bounds of the boundary that decides its differing label (a "
              "silhouette, a triangle edge, a shadow edge, N·L = 0, a cell edge; phongref.native.margins "
              "derives each bound from both renderers' formulas); any other flip is a model error (e.g. a "
              "shadow ray that misses an object), however few"),
    Threshold("edge_max_rel", "<=", 1e-3,
              "max |native - reference| of a sample on a label boundary (silhouette, shadow edge) whose "
              "labels agree, over the reference maximum: there the normal changes arbitrarily fast with "
              "the hit point, so float32 rounding of the hit moves the sample (measured up to 9.2e-5, "
              "depth_cue; Mitsuba's own llvm and scalar variants differ by 2e-5 at a sphere's top); "
              "1e-3 is idiff's hardfail level"),
)}


#: The checks of a Whitted render's ill-conditioned samples (phongref.compare.verdicts.edge_flips).
WHITTED_CHECKS: dict[str, Threshold] = {t.metric: t for t in (
    Threshold("ill_max_ratio", "<=", 20.0,
              "an ill-conditioned sample (4 ulps of perturbation of its rays move it by more than 1e-6 of "
              "the maximum) may differ by at most 20 times what the perturbation moved it: the renderers' "
              "roundings differ by about that much at every bounce, and two perturbed tries only estimate "
              "the amplification (measured up to 4.9 over the Whitted setups and a glass teapot at depth 8, "
              "at three sizes each)"),
    Threshold("ill_percent", "<=", 25.0,
              "share of samples (%) too ill-conditioned to compare at float32 precision: beyond a quarter "
              "of the image the pixel thresholds judge too little of it (lower render.max_depth; measured "
              "up to 6.8 % for a glass teapot at depth 8, 3.4 % for whitted_mirrors)"),
)}


def _with_overrides(overrides: dict[str, tuple[float, str]], why: str) -> list[Threshold]:
    """:data:`DEFAULTS` with ``overrides`` (metric → value, reason) applied, each saying ``why``."""
    out = []
    for metric, t in DEFAULTS.items():
        if metric in overrides:
            value, reason = overrides[metric]
            t = Threshold(metric, t.op, value, f"{reason} ({why}; default {format_number(t.value)})")
        out.append(t)
    return out


def thresholds_for(name: str, samples: int | None = None, scene=None) -> list[Threshold]:
    """The thresholds of a named comparison: defaults with its overrides.

    With ``samples`` (a label-aware comparison of that many samples), the
    label checks too; with ``scene``, the overrides of its traits
    (:data:`SCENE_OVERRIDES`).
    """
    overrides = dict(OVERRIDES.get(name, {}))
    for trait in sorted(scene_traits(scene)) if scene is not None else ():
        for metric, (value, reason) in SCENE_OVERRIDES[trait].items():
            if metric not in overrides or value > overrides[metric][0]:  # the loosest applies
                overrides[metric] = (value, reason)
    exponent = specular_exponent(scene) if scene is not None else 0.0
    # Below n ≈ 17 the rule gives less than the default, which then holds.
    allowed_n = EXPONENT_MAX_REL * exponent if exponent > EXPONENT_RULE_FROM else 0.0
    if allowed_n > overrides.get("max_rel", (DEFAULTS["max_rel"].value, ""))[0]:
        why = (f"a specular exponent n = {exponent:g}: (R·V)^n multiplies the float32 rounding of R·V by "
               f"n ({EXPONENT_MAX_REL:g} per unit of n)")
        overrides["max_rel"] = (allowed_n, why)
        # In absolute terms, of the brightest highlight the scene can make (ks·Ip).
        peak = max([float(np.max(m.ks)) for m in scene.materials.values() if not is_texture(m.ks)] + [1.0])
        peak *= max([max(light.intensity) for light in scene.lights] + [1.0])
        if allowed_n * peak > overrides.get("max_abs", (DEFAULTS["max_abs"].value, ""))[0]:
            overrides["max_abs"] = (allowed_n * peak, why + f", of the brightest highlight ks·Ip = {peak:g}")
        overrides.setdefault("fail_percent", (1.0, why + ": the highlights' pixels pass idiff's 1e-5"))
    rate = bitmap_rate(scene) if scene is not None else 0.0
    # On a mesh the uv comes from Mitsuba's (Embree's) float32 barycentrics: about 3× less exact.
    per_texel = BITMAP_RATE_MAX_REL * (3 if "textured_mesh" in scene_traits(scene) else 1) if rate else 0.0
    allowed = per_texel * rate
    if allowed > DEFAULTS["max_rel"].value:
        why = (f"a bitmap of {rate:g} texels per unit of uv: the renderers' float32 uvs differ by ~1e-7, "
               f"which the texture's slope scales ({per_texel:g} per texel per unit)")
        for metric in ("max_rel", "max_abs"):
            if allowed > overrides.get(metric, (DEFAULTS[metric].value, ""))[0]:
                overrides[metric] = (allowed, why)
        # PSNR at that error level everywhere (it is a mean; the bound is the worst case).
        psnr = min(DEFAULTS["psnr"].value, -20 * math.log10(allowed))
        if psnr < overrides.get("psnr", (DEFAULTS["psnr"].value, ""))[0]:
            overrides["psnr"] = (psnr, why)
        # The same differences put pixels over idiff's fixed 1e-5 fail level; max_rel bounds them.
        overrides["fail_percent"] = (100.0, f"a bitmap of {rate:g} texels per unit of uv puts float32 uv "
                                            "differences over the 1e-5 fail level; max_rel bounds them")
    out = _with_overrides(overrides, "override")
    if samples is not None:
        whitted = "whitted" in scene_traits(scene) if scene is not None else False
        out.extend(LABEL_CHECKS.values())
        if whitted:
            out.extend(WHITTED_CHECKS.values())
            out.append(tree_tie_threshold(samples))
    return out


def evaluate(metrics: Metrics, thresholds: list[Threshold], extra: dict[str, float] | None = None
             ) -> list[Check]:
    """Each threshold checked against the measured metrics (and ``extra`` values by name)."""
    checks = []
    for t in thresholds:
        source = extra if extra and t.metric in extra else None
        measured = float(source[t.metric]) if source else float(getattr(metrics, t.metric))
        checks.append(Check(t, measured, t.holds(measured)))
    return checks


# --------------------------------------------------------------------------
# ``phongref check``: an outside renderer's image against a setup
#
# An independent renderer traces other rays (its own sample positions, filter
# and float rounding), so the table above, which allows only float32
# rounding, would fail every correct one. These thresholds allow what two
# correct renderers of the same scene differ by (antialiasing, 8-bit
# quantisation) and no more; each reason gives the measured margins
# (tests/test_check.py holds the calibration cases).

#: Per-pixel fail level (linear, largest channel) for an independent
#: renderer: the ``-fail 0.016 -failpercent 1`` of Blender's render
#: regression tests (blender/blender, tests/python/modules/render_report.py),
#: which apply it to 8-bit sRGB PNGs; phongref applies it to linear values.
INDEPENDENT_FAIL = 0.016

#: Pixels within this many pixels of a reference pixel may take its value
#: (the antialiasing allowance of ``fail_percent_aa``).
AA_RADIUS = 1

INDEPENDENT: dict[str, Threshold] = {t.metric: t for t in (
    Threshold("fail_percent_aa", "<=", 1.0,
              f"share of pixels (%) off by more than {INDEPENDENT_FAIL:g} (linear) beyond the range of the "
              "reference's 3x3 neighbourhood, at Blender's fail / failpercent levels; the allowance "
              "absorbs antialiasing at silhouettes and shadow edges (every setup at 1 spp against "
              "4 spp: <= 0.93 % at 48 px, <= 0.42 % at 64 px, 2.4 % at 64 px without it); a mirrored "
              "image gives >= 25 %, a missing shadow >= 6 %"),
    Threshold("bias_percent", "<=", 2.0,
              "total light against the reference's, worst channel (%): antialiasing moves light "
              "between neighbouring pixels but does not create it (1 spp against 4 spp: <= 1.45 % at "
              "48 px, <= 1.31 % at 64 px; a PNG round trip <= 0.65 %); kd or a light 5 % off gives "
              ">= 2.4 % in every setup but depth_cue (0.43 %: its fog dilutes kd)"),
    Threshold("flip_mean", "<=", 0.08,
              "mean FLIP of the display images: antialiasing alone <= 0.042 at 48 px and more; a "
              "mirrored image >= 0.15, a missing shadow >= 0.087"),
    Threshold("ssim", ">=", 0.9,
              "SSIM of the display images, a guard on structure: antialiasing alone >= 0.916 at 48 px "
              "and more; a mirrored image 0.48-0.93, a missing shadow <= 0.89"),
    Threshold("delta_e_mean", "<=", 2.0,
              "mean CIEDE2000 of the display images (1 is just noticeable side by side): antialiasing "
              "alone <= 1.1 at 48 px and more; a mirrored image >= 3.1, a missing shadow >= 2.8"),
)}

#: Images smaller than this (smaller side) are checked, with a note: their
#: antialiasing differences approach the thresholds above.
INDEPENDENT_MIN_SIDE = 48



# --------------------------------------------------------------------------
# ``phongref compare --against povray``: POV-Ray's render of the exported scene
#
# POV-Ray traces the same rays (one through each stratum centre) in double
# precision, but writes its image as OpenEXR half floats: 11 significant bits,
# so a value v comes back rounded by up to 2^-11·v (2.4e-4 near 0.7). A sample
# is explained when it differs by at most that rounding plus FLOAT_SLACK of the
# maximum (phongref.compare.povray); POV-Ray gives no labels, so the samples it
# decides differently at silhouettes and shadow edges are bounded by their share
# (measured on every exportable setup at 48x36 1 spp, 64x48 4 spp, 97x61 9 spp,
# their own size and 512x384 samples; docs/design.md, "POV-Ray").

#: The largest relative rounding of a half float (10 stored mantissa bits).
HALF_ROUNDING = 2.0 ** -11

#: Share of all samples (%) that half-float rounding may leave unexplained.
POVRAY_EDGE_PERCENT = 0.5
#: Unexplained samples off every native label boundary, per sample (one always allowed).
POVRAY_OFF_EDGE_SHARE = 2e-5


def povray_thresholds(peak: float, samples: int) -> list[Threshold]:
    """The checks of a comparison with POV-Ray: half-float pixel thresholds and the sample checks.

    ``peak`` is POV-Ray's largest sample value, ``samples`` the number of samples compared.
    """
    bound = HALF_ROUNDING + DEFAULTS["max_rel"].value
    half = (f"POV-Ray writes half floats, which round a value v by up to 2^-11·v "
            f"(2.4e-4 near 0.7), plus the {DEFAULTS['max_rel'].value:g} of float32 rounding")
    allowed = max(1, math.ceil(POVRAY_OFF_EDGE_SHARE * samples))
    overrides = {
        "max_rel": (bound, f"max |native - POV-Ray| over POV-Ray's maximum: {half}"),
        "max_abs": (max(DEFAULTS["max_abs"].value, bound * peak),
                    f"no pixel off by more than half-float rounding of the brightest value "
                    f"({peak:.4g}): {half}"),
        "fail_percent": (100.0, f"half-float rounding exceeds idiff's {IDIFF_FAIL:g} fail level at almost "
                                "every pixel; the two sample checks bound the samples it does not explain"),
        "psnr": (-20 * math.log10(HALF_ROUNDING),
                 "half-float rounding of every value up to 1 by its largest, 2^-11, gives 66.2 dB"),
        # The display metrics see the rounding through sRGB (steep near black) and their own nonlinear
        # colour spaces: measured over the exportable setups at 48x36 1 spp to their own size.
        "delta_e_mean": (0.02, "half-float rounding alone: measured up to 0.0091 (teapot at 48x36, 1 spp), "
                               "far below the ΔE2000 of 1 that is just noticeable"),
        "delta_e_p99": (0.1, "half-float rounding alone: measured up to 0.031 (texture_checkerboard at "
                             "48x36, 1 spp) in the worst percent of pixels"),
        "flip_mean": (3e-3, "half-float rounding alone: measured up to 1.3e-3 (ambient at 97x61, 9 spp: "
                            "FLIP raises small colour differences to a power below 1, so flat regions count "
                            "most)"),
    }
    out = _with_overrides(overrides, "POV-Ray")
    out.append(Threshold(
        "povray_edge_percent", "<=", POVRAY_EDGE_PERCENT,
        "share of samples (%) whose difference half-float rounding does not explain: POV-Ray gives no "
        "labels, and a sample within rounding of a silhouette or shadow edge falls either way (measured up "
        "to 0.344 %: attenuation_inverse_square at 97x61, 9 spp, where the near rectangle's edge lies "
        "exactly on a column of samples; <= 0.012 % elsewhere); a wrong coefficient or light leaves most "
        "samples unexplained"))
    out.append(Threshold(
        "povray_off_edge", "<=", allowed,
        f"unexplained samples off every label boundary of the native render: at most "
        f"{POVRAY_OFF_EDGE_SHARE:g} of the {samples} samples, rounded up; POV-Ray's shadow rays start at the "
        "hit point and ignore blockers within 1e-3, and slip through shared mesh edges (measured: 2 of "
        "196 608 samples of teapot at 512x384 samples, 1 of 53 253 of mesh_shadows at 97x61, 9 spp); a "
        "model error moves whole regions"))
    return out
