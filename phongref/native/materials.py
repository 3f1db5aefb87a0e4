"""Material and light parameters as arrays, gathered per hit for the shading."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from phongref.scene import Bitmap, Bump, Material, Scene, Texture, is_texture

__all__ = ["ShadingTables", "gather", "textured"]

f32 = np.float32


@dataclass
class ShadingTables:
    """The scene's materials and lights as arrays, indexed by material id.

    Colours are stored ``(3, M)`` so that gathering them per sample gives the
    ``(3, N)`` memory layout the renderer works in. A field that holds a
    texture is 0 in its table and listed in ``textures`` (field → material
    id → texture), to be looked up at each hit's uv (:func:`textured`).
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
    textures: dict[str, dict[int, Texture]] = field(default_factory=dict)
    bumps: dict[int, Bump] = field(default_factory=dict)  # material id → its bump map
    normal_maps: dict[int, Bitmap] = field(default_factory=dict)  # material id → its normal map

    @property
    def needs_uv(self) -> bool:
        """Whether any material holds a texture, a bump or a normal map (the hits then need their uv)."""
        return bool(self.textures) or bool(self.bumps) or bool(self.normal_maps)

    def has(self, name: str) -> bool:
        """Whether field ``name`` can be non-zero anywhere (a non-zero constant or a texture)."""
        return bool(getattr(self, name).any()) or name in self.textures

    @classmethod
    def from_scene(cls, scene: Scene) -> ShadingTables:
        mats = list(scene.materials.values())

        def col(attr: str) -> np.ndarray:
            zero = 0.0 if attr in Material.TEXTURABLE_SCALARS else (0.0, 0.0, 0.0)
            return np.array([zero if is_texture(getattr(m, attr)) else getattr(m, attr) for m in mats],
                            dtype=f32)

        textures: dict[str, dict[int, Texture]] = {}
        for i, m in enumerate(mats):
            for name, tex in m.textures.items():
                textures.setdefault(name, {})[i] = tex

        return cls(ki=col("ki").T.copy(), ka=col("ka"), kd=col("kd"), ks=col("ks"), n=col("n"),
                   Od=col("Od").T.copy(), Os=col("Os").T.copy(),
                   blinn=np.array([m.lobe == "blinn" for m in mats], dtype=bool),
                   Ia=np.asarray(scene.ambient, f32),
                   background=np.asarray(scene.render.background, f32), textures=textures,
                   bumps={i: m.bump for i, m in enumerate(mats) if m.bump is not None},
                   normal_maps={i: m.normal_map for i, m in enumerate(mats) if m.normal_map is not None})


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




def textured(tables: ShadingTables, name: str, values, m: np.ndarray, uv: np.ndarray | None):
    """Per-sample values of field ``name`` (as :func:`gather` gives them) with its textures looked up.

    The hits of a material whose field is a texture take the texture's value
    at their uv (RGB, or the luminance for a scalar field).
    """
    from phongref.native.textures import evaluate, evaluate_scalar

    texs = tables.textures.get(name)
    if not texs:
        return values
    colour = name not in Material.TEXTURABLE_SCALARS
    shape = (m.shape[0], 3) if colour else (m.shape[0],)
    out = np.empty((3, m.shape[0]), f32).T if colour else np.empty(shape, f32)
    out[...] = values
    for mat, tex in texs.items():
        rows = np.flatnonzero(m == mat)
        if rows.size:
            out[rows] = evaluate(tex, uv[rows]) if colour else evaluate_scalar(tex, uv[rows])
    return out
