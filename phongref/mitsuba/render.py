"""Render a phongref scene with Mitsuba 3."""

from __future__ import annotations

import os
import signal
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager

import numpy as np

from phongref.errors import PhongrefError, RenderError
from phongref.interrupts import deferred_interrupts
from phongref.memory import mitsuba_render_bytes, require_render_memory
from phongref.mitsuba.variant import FAST_VARIANT, choose_variant, in_probe, probe_variant
from phongref.native.film import SampleImage
from phongref.scene import MeshObject, Scene

__all__ = ["set_variant", "render_mitsuba", "render_mitsuba_samples", "render_mitsuba_terms",
           "load_mitsuba_scene"]


def _import_mitsuba():
    """Import Mitsuba; where the LLVM probe failed, without drjit's own complaints.

    drjit tries to load libLLVM when it is imported and prints why it could
    not straight to the process's stderr. phongref has already said so in one
    warning, so those lines are silenced for that one import.
    """
    if "drjit" in sys.modules or in_probe() or probe_variant(FAST_VARIANT) is None:
        with deferred_interrupts():  # a half-imported drjit would not survive Ctrl-C
            import mitsuba

        return mitsuba
    sys.stderr.flush()
    saved, devnull = os.dup(2), os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 2)
        with deferred_interrupts():
            import mitsuba
    finally:
        os.dup2(saved, 2)
        os.close(saved)
        os.close(devnull)
    return mitsuba


@contextmanager
def _python_sigint() -> Iterator[None]:
    """Give Python its Ctrl-C handler back after Mitsuba renders.

    ``mi.render`` installs its own C-level SIGINT handler and leaves it
    installed (Python's ``signal.getsignal`` still reports its own): a Ctrl-C
    during later pure-Python work then crashed the process (a segfault inside
    numpy, seen with a native render after a Mitsuba one). Re-installing the
    handler Python believes in restores the ``KeyboardInterrupt``.
    """
    main = threading.current_thread() is threading.main_thread()
    saved = signal.getsignal(signal.SIGINT) if main else None
    try:
        yield
    finally:
        if main and saved is not None:
            signal.signal(signal.SIGINT, saved)


def _render(ms, **kwargs) -> np.ndarray:
    """``mi.render(ms, **kwargs)`` as float32, raising ``KeyboardInterrupt`` if Ctrl-C cut it short.

    The scalar variants' render loop catches Ctrl-C itself, stops, and returns
    the partial (mostly black) image as if it were complete; only the
    integrator's ``should_stop()`` tells. (The llvm variants raise.)
    """
    with _python_sigint():
        try:
            image = np.array(_import_mitsuba().render(ms, **kwargs), dtype=np.float32)
        except RuntimeError as exc:
            # e.g. "[Sampler] sample_count should be a multiple of samples_per_wavefront!" when
            # W·H·spp outgrows one wavefront: one line, not drjit's chained traceback.
            cause = exc.__cause__ or exc.__context__ or exc
            if isinstance(cause, PhongrefError):  # phongref's own integrator refused (a runaway ray tree)
                raise cause from None
            first = next((line for line in str(cause).splitlines() if line.strip()), str(exc))
            raise RenderError(f"Mitsuba could not render this scene: {first.strip()} "
                              "(try a smaller --width/--height or --spp)") from None
    if ms.integrator().should_stop():
        raise KeyboardInterrupt
    return image


def set_variant(variant: str | None = None) -> str:
    """Activate ``variant`` (default: :func:`choose_variant`) with phongref's plugins."""
    from phongref.mitsuba.plugins import register

    name = variant or choose_variant().name
    mi = _import_mitsuba()
    if name not in mi.variants():
        raise RenderError(f"Mitsuba variant {name!r} is not available "
                          f"(available: {', '.join(mi.variants())})")
    if mi.variant() != name:
        mi.set_variant(name)
    # Python plugins are slow in scalar mode and Mitsuba says so on every
    # load; phongref warns once itself (variant.choose_variant).
    mi.set_log_level(mi.LogLevel.Error)
    register()
    return name


def load_mitsuba_scene(scene: Scene, variant: str | None = None):
    """The ``mi.Scene`` of ``scene`` in ``variant``."""
    from phongref.mitsuba.translate import to_mitsuba_dict, translate

    set_variant(variant)
    ms = _import_mitsuba().load_dict(to_mitsuba_dict(translate(scene)))
    ms.integrator().source = scene.source  # named by the integrator's refusals
    return ms


def render_mitsuba(scene: Scene, variant: str | None = None, seed: int = 0) -> np.ndarray:
    """Render ``scene`` with Mitsuba; linear RGB float32 ``(height, width, 3)``.

    The variant defaults to the one :func:`~phongref.mitsuba.variant.choose_variant`
    picks (llvm_ad_rgb where it works, else scalar_rgb).
    """
    r = scene.render
    require_render_memory(mitsuba_render_bytes(r.width, r.height, r.spp),
                          f"a Mitsuba render of {r.width}×{r.height} at {r.spp} spp", scene, "mitsuba")
    ms = load_mitsuba_scene(scene, variant)
    return _render(ms, seed=seed, spp=scene.render.spp)


def render_mitsuba_samples(scene: Scene, variant: str | None = None, seed: int = 0) -> SampleImage:
    """Render ``scene`` with Mitsuba sample by sample, with each sample's labels.

    Mitsuba renders a k-times larger image at 1 spp, one ray through each
    pixel centre: exactly the stratum centres of ``scene`` (see
    :mod:`phongref.native.film`). The ``classic`` integrator returns the labels as
    AOVs, computed from Mitsuba's own intersection and shadow rays.
    """
    from phongref.mitsuba.translate import to_mitsuba_dict, translate

    r = scene.render
    k = r.strata
    require_render_memory(mitsuba_render_bytes(r.width * k, r.height * k, 1, 2 + len(scene.lights)),
                          f"a sample-by-sample Mitsuba render of {r.width}×{r.height} at {r.spp} spp", scene,
                          "mitsuba")
    set_variant(variant)
    mi = _import_mitsuba()
    k = scene.render.strata
    tree = translate(scene)
    tree["integrator"]["label_lights"] = len(scene.lights)
    tree["integrator"]["label_meshes"] = ",".join(
        f"object_{i}" for i, obj in enumerate(scene.objects) if isinstance(obj, MeshObject))
    film = tree["sensor"]["film"]
    film["width"], film["height"] = scene.render.width * k, scene.render.height * k
    tree["sensor"]["sampler"]["sample_count"] = 1
    # optimize=False: Mitsuba would merge rectangles sharing a BSDF into one shape,
    # and the labels need each object apart.
    ms = mi.load_dict(to_mitsuba_dict(tree), optimize=False)
    ms.integrator().source = scene.source
    out = _render(ms, seed=seed, spp=1)
    labels = np.rint(out[..., 3:]).astype(np.int32)
    return SampleImage(np.ascontiguousarray(out[..., :3]), labels, k)


def render_mitsuba_terms(scene: Scene, variant: str | None = None, seed: int = 0
                         ) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Render ``scene`` with Mitsuba, and each term of the model as its own image.

    The ``classic`` integrator returns the terms as AOVs (three channels
    each, filtered like the render), computed with Mitsuba's own BSDF
    components, emitters and shadow rays; see
    :func:`phongref.native.terms.term_names` for the names and order.
    Returns the render ``(H, W, 3)`` and ``{name: (H, W, 3)}``, float32.
    """
    from phongref.mitsuba.translate import to_mitsuba_dict, translate
    from phongref.native.terms import term_names

    r = scene.render
    names = term_names(scene)
    require_render_memory(mitsuba_render_bytes(r.width, r.height, r.spp, 3 * len(names)),
                          f"the {len(names)} term images of a Mitsuba render of {r.width}×{r.height} at "
                          f"{r.spp} spp", scene, "mitsuba")
    set_variant(variant)
    mi = _import_mitsuba()
    tree = translate(scene)
    tree["integrator"]["terms"] = ",".join(names)
    ms = mi.load_dict(to_mitsuba_dict(tree))
    ms.integrator().source = scene.source
    out = _render(ms, seed=seed, spp=r.spp)
    terms = {name: np.ascontiguousarray(out[..., 3 + 3 * i:6 + 3 * i]) for i, name in enumerate(names)}
    return np.ascontiguousarray(out[..., :3]), terms
