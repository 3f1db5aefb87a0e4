"""Material and light parameters as arrays, gathered per hit for the shading."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from phongref.scene import Scene

__all__ = ["ShadingTables", "gather"]

f32 = np.float32


@dataclass
class ShadingTables:
    """The scene's materials and lights as arrays, indexed by material id.

    Colours are stored ``(3, M)`` so that gathering them per sample gives the
    ``(3, N)`` memory layout the renderer works in.
    """

    ki: np.ndarray
    ka: np.ndarray
    kd: np.ndarray
    ks: np.ndarray
    n: np.ndarray
    Od: np.ndarray
    Os: np.ndarray
    blinn: np.ndarray
    Ia: np.ndarray
    background: np.ndarray

    @classmethod
    def from_scene(cls, scene: Scene) -> ShadingTables:
        mats = list(scene.materials.values())

        def col(attr: str) -> np.ndarray:
            return np.array([getattr(m, attr) for m in mats], dtype=f32)

        return cls(ki=col("ki").T.copy(), ka=col("ka"), kd=col("kd"), ks=col("ks"), n=col("n"),
                   Od=col("Od").T.copy(), Os=col("Os").T.copy(),
                   blinn=np.array([m.lobe == "blinn" for m in mats], dtype=bool),
                   Ia=np.asarray(scene.ambient, f32),
                   background=np.asarray(scene.render.background, f32))


def gather(table: np.ndarray, m: np.ndarray) -> np.ndarray | np.float32:
    """Per-sample values of a material table, indexed by material ids ``m``.

    Colour tables are ``(3, M)`` and give ``(N, 3)`` in ``(3, N)`` memory;
    scalar tables ``(M,)`` give ``(N,)``, or a plain scalar when every
    material has the same value (the common case, and much cheaper).
    """
    first = table[..., :1]
    uniform = bool((table == first).all())
    if table.ndim == 2:
        if uniform:
            return np.multiply.outer(first[:, 0], np.ones(m.shape[0], f32)).T
        return np.take(table, m, axis=-1).T
    return first[0] if uniform else np.take(table, m)


