"""The hit record keeps the surface's own normals and says which side was hit."""

import numpy as np

from phongref import parse_scene
from phongref.native.shapes import Geometry


def scene_of(objects):
    return parse_scene({"camera": {"origin": [0.0, 0.0, 5.0], "target": [0.0, 0.0, 0.0], "up": [0.0, 1.0, 0.0]},
                        "materials": {"m": {"kd": 1.0}}, "objects": objects})


def trace(objects, o, d):
    o = np.asarray(o, np.float32)
    d = np.asarray(d, np.float32)
    d = d / np.linalg.norm(d, axis=-1, keepdims=True)
    return Geometry(scene_of(objects)).trace(o, d)


def test_rectangle_from_behind_keeps_its_normal_and_says_back():
    rect = {"type": "rectangle", "material": "m"}  # z = 0, normal +z
    idx, hits = trace([rect], [0.0, 0.0, -3.0], [[0.0, 0.0, 1.0], [0.1, 0.0, 1.0]])
    assert list(idx) == [0, 1]
    np.testing.assert_array_equal(hits.ng, [[0, 0, 1], [0, 0, 1]])
    assert not hits.front.any()
    np.testing.assert_array_equal(hits.n, [[0, 0, -1], [0, 0, -1]])  # turned to the viewer
    np.testing.assert_allclose(hits.t, [3.0, np.hypot(0.3, 3.0)], rtol=1e-6)
    assert (hits.prim == -1).all() and hits.bary is None


def test_sphere_from_inside_is_a_back_hit_with_the_outward_normal():
    sphere = {"type": "sphere", "center": [0.0, 0.0, 0.0], "radius": 2.0, "material": "m"}
    _, hits = trace([sphere], [0.0, 0.0, 0.0], [[1.0, 0.0, 0.0]])
    np.testing.assert_allclose(hits.ng, [[1.0, 0.0, 0.0]], atol=1e-7)
    np.testing.assert_allclose(hits.p, [[2.0, 0.0, 0.0]], atol=1e-6)
    assert not hits.front[0] and hits.side[0] == -1
    _, outside = trace([sphere], [0.0, 0.0, 5.0], [[0.0, 0.0, -1.0]])
    assert outside.front[0] and outside.side[0] == 1
    np.testing.assert_allclose(outside.ns, [[0.0, 0.0, 1.0]], atol=1e-7)
