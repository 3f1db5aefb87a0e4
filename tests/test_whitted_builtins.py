"""Whitted's tree sum against Mitsuba's own path tracer, with Mitsuba's built-in plugins only.

Emissive checkerboard rectangles (``area`` emitters, black BSDF), a
``dielectric`` sphere (ior 1.5) and a ``conductor`` sphere (``material:
none``, specular reflectance 0.8), no lights: Mitsuba's ``path`` integrator
samples reflection or refraction at the glass with probability F, so its
mean is the deterministic tree ``L = F·L_r + (1 − F)·L_t`` (η² cancels for a
camera and emitters outside the closed sphere), the mirror's ``0.8·L_r``:
exactly what phongref's native Whitted tracer sums for the same scene
(emission ``ki`` for the rectangles, ``fresnel`` glass, ``kr = 0.8``). Each
pixel centre's Mitsuba mean is z-tested against the native value. None of
phongref's Mitsuba plugins is involved.
"""

import numpy as np
import pytest

from phongref import parse_scene
from phongref.mitsuba import variant as mv

W, H, SPP = 24, 18, 2048
C0, C1 = [0.9, 0.6, 0.2], [0.15, 0.3, 0.8]
WALL = {"scale": [3.0, 2.0, 1.0], "translate": [0.0, 0.5, -3.0]}
FLOOR = {"scale": [3.0, 3.0, 1.0], "rotate": -90.0, "translate": [0.0, -1.0, 0.0]}


def native_scene():
    def rect(t, material):
        steps = [{"scale": t["scale"]}]
        if "rotate" in t:
            steps.append({"rotate": [1.0, 0.0, 0.0], "angle": t["rotate"]})
        steps.append({"translate": t["translate"]})
        return {"type": "rectangle", "material": material, "transform": steps}

    return parse_scene({
        "render": {"width": W, "height": H, "spp": 1, "integrator": "whitted", "max_depth": 14,
                   "shadows": False},
        "camera": {"origin": [0.013, 0.31, 4.0], "target": [0.0, 0.0, 0.0], "up": [0.0, 1.0, 0.0], "fov": 50.0},
        "materials": {
            "wall": {"ki": {"checkerboard": {"colour0": C0, "colour1": C1, "scale": [6.0, 4.0]}}},
            "floor": {"ki": {"checkerboard": {"colour0": C1, "colour1": C0, "scale": [6.0, 6.0]}}},
            "glass": {"ior": 1.5, "fresnel": True},
            "metal": {"kr": 0.8},
        },
        "objects": [rect(WALL, "wall"), rect(FLOOR, "floor"),
                    {"type": "sphere", "center": [-0.6, 0.0, 0.0], "radius": 0.7, "material": "glass"},
                    {"type": "sphere", "center": [0.8, -0.2, -0.6], "radius": 0.6, "material": "metal"}],
    }, "<built-ins cross-check>")


def mitsuba_means(scene):
    import drjit as dr
    import mitsuba as mi

    mi.set_variant(mv.FAST_VARIANT)

    def rect(t, c0, c1, su, sv):
        m = mi.ScalarTransform4f().translate(t["translate"])
        if "rotate" in t:
            m = m @ mi.ScalarTransform4f().rotate([1.0, 0.0, 0.0], t["rotate"])
        m = m @ mi.ScalarTransform4f().scale(t["scale"])
        return {"type": "rectangle", "to_world": m, "bsdf": {"type": "diffuse", "reflectance": 0.0},
                "emitter": {"type": "area", "radiance": {
                    "type": "checkerboard", "color0": {"type": "rgb", "value": c0},
                    "color1": {"type": "rgb", "value": c1}, "to_uv": mi.ScalarTransform3f().scale([su, sv])}}}

    cam = scene.camera
    s = mi.load_dict({
        "type": "scene",
        "integrator": {"type": "path", "max_depth": 16, "rr_depth": 1000},
        "sensor": {"type": "perspective", "fov": cam.fov, "fov_axis": "x",
                   "to_world": mi.ScalarTransform4f().look_at(cam.origin, cam.target, cam.up),
                   "film": {"type": "hdrfilm", "width": W, "height": H, "rfilter": {"type": "box"}}},
        "wall": rect(WALL, C0, C1, 6.0, 4.0),
        "floor": rect(FLOOR, C1, C0, 6.0, 6.0),
        "glass": {"type": "sphere", "center": [-0.6, 0.0, 0.0], "radius": 0.7,
                  "bsdf": {"type": "dielectric", "int_ior": 1.5, "ext_ior": 1.0}},
        "metal": {"type": "sphere", "center": [0.8, -0.2, -0.6], "radius": 0.6,
                  "bsdf": {"type": "conductor", "material": "none", "specular_reflectance": 0.8}},
    })
    n = W * H * SPP
    idx = dr.arange(mi.UInt32, n)
    pixel = idx // SPP
    x, y = mi.Float(pixel % W), mi.Float(pixel // W)
    sampler = mi.load_dict({"type": "independent"})
    sampler.seed(7, n)
    sensor = s.sensors()[0]
    # Pixel centres, as the native spp = 1 samples (mi.render would jitter them).
    ray, _ = sensor.sample_ray(0.0, 0.5, mi.Point2f((x + 0.5) / W, (y + 0.5) / H), mi.Point2f(0.5))
    L, _, _ = s.integrator().sample(s, sampler, ray)
    values = np.stack([np.array(L[k]) for k in range(3)], -1).reshape(H, W, SPP, 3)
    return values.mean(axis=2), values.std(axis=2, ddof=1) / np.sqrt(SPP)


def test_whitted_tree_sum_is_the_mean_of_mitsubas_path_tracer():
    if mv.probe_variant(mv.FAST_VARIANT) is not None:
        pytest.skip(f"{mv.FAST_VARIANT} cannot render here")
    from phongref.native import render

    scene = native_scene()
    expected = render(scene).astype(np.float64)
    mean, sem = mitsuba_means(scene)
    assert expected.max() > 0.5  # the emitters are in view
    # Pixels whose paths never split (no glass) have (almost) no spread: they must agree outright
    # (Mitsuba's rgb emitters come back within 2e-5, with a ~1e-7 spread, measured).
    deterministic = (sem < 1e-5).all(axis=-1)
    assert deterministic.sum() > 50
    assert np.abs(mean - expected)[deterministic].max() < 1e-4
    z = ((mean - expected) / np.maximum(sem, 1e-30))[~deterministic]
    z = z[sem[~deterministic] >= 1e-5]
    assert z.size > 100  # the glass ball covers many pixels
    # A correct tree sum: z ~ N(0, 1). Off by a Fresnel factor or an η², the mean shifts by many σ.
    assert abs(z.mean()) < 0.3 and 0.8 < z.std() < 1.25 and np.abs(z).max() < 5.5, (z.mean(), z.std(), np.abs(z).max())
