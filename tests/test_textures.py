"""Textures (checkerboard, bitmap) on material fields: lookups against hand-computed texels, both renderers."""

import math

import numpy as np
import png
import pytest

from phongref import SceneError, parse_scene
from phongref.compare import compare_samples
from phongref.mitsuba.render import render_mitsuba_samples
from phongref.native import render_samples
from phongref.native.textures import evaluate, evaluate_scalar
from phongref.scene import Bitmap, Checkerboard


def srgb(c8):
    """The sRGB EOTF written out (IEC 61966-2-1), for 8-bit values."""
    c = c8 / 255.0
    return c / 12.92 if c <= 0.04045 else ((c + 0.055) / 1.055) ** 2.4


def write_png(path, texels, mode="RGB"):
    planes = {"L": 1, "LA": 2, "RGB": 3, "RGBA": 4}[mode]
    h, w = texels.shape[:2]
    png.from_array(np.asarray(texels, np.uint8).reshape(h, w * planes), mode).save(str(path))


# A 2×3 texture (rows v, columns u): hand-chosen 8-bit values.
TEXELS = np.array([[[0, 10, 20], [100, 110, 120], [200, 210, 220]],
                   [[30, 40, 50], [130, 140, 150], [230, 240, 250]]], dtype=np.uint8)


def linear(row, col):
    return np.array([srgb(c) for c in TEXELS[row, col]])


@pytest.fixture
def bitmap(tmp_path):
    path = tmp_path / "t.png"
    write_png(path, TEXELS)

    def make(filter="bilinear", wrap="repeat", scale=(1.0, 1.0)):
        s = scene({"Od": {"bitmap": str(path), "filter": filter, "wrap": wrap, "scale": list(scale)}})
        return s.materials["m"].Od
    return make


def scene(fields, objects=None, size=(48, 36), spp=4, **top):
    mat = {"ka": 0.2, "kd": 0.7, "ks": 0.3, "n": 15.0, **fields}
    return parse_scene({
        "render": {"width": size[0], "height": size[1], "spp": spp}, "ambient": [0.4, 0.4, 0.4],
        "camera": {"origin": [0.0, 0.6, 4.5], "target": [0.0, 0.0, 0.0], "up": [0.0, 1.0, 0.0]},
        "lights": [{"type": "point", "position": [-3.0, 4.0, 4.0], "intensity": [1.0, 1.0, 1.0]}],
        "materials": {"m": mat},
        "objects": objects or [{"type": "sphere", "center": [0.0, 0.0, 0.0], "radius": 1.0, "material": "m"}],
        **top}, "<texture test>")


def test_bitmap_texels_are_srgb_decoded_and_row_zero_is_v_zero(bitmap):
    tex = bitmap(filter="nearest")
    # Texel (row r, col c) covers u in [c/3, (c+1)/3), v in [r/2, (r+1)/2).
    uv = np.array([[0.1, 0.2], [0.5, 0.2], [0.9, 0.2], [0.1, 0.7], [0.5, 0.9], [0.99, 0.99]], np.float32)
    expected = [linear(0, 0), linear(0, 1), linear(0, 2), linear(1, 0), linear(1, 1), linear(1, 2)]
    np.testing.assert_allclose(evaluate(tex, uv), expected, atol=1e-7)


def test_bilinear_is_exact_at_texel_centres_and_mixes_between_them(bitmap):
    tex = bitmap()
    centres = np.array([[0.5 / 3, 0.25], [1.5 / 3, 0.75]], np.float32)
    np.testing.assert_allclose(evaluate(tex, centres), [linear(0, 0), linear(1, 1)], atol=2e-7)
    # A quarter of the way from texel (0, 0)'s centre to (0, 1)'s, and halfway down to row 1.
    u, v = (0.5 + 0.25) / 3, 0.5
    mix = 0.5 * (0.75 * linear(0, 0) + 0.25 * linear(0, 1)) + 0.5 * (0.75 * linear(1, 0) + 0.25 * linear(1, 1))
    np.testing.assert_allclose(evaluate(tex, np.array([[u, v]], np.float32))[0], mix, atol=3e-7)


@pytest.mark.parametrize("wrap, u, col", [
    ("repeat", 1.1, 0), ("repeat", -0.1, 2), ("clamp", 1.7, 2), ("clamp", -3.0, 0),
    ("mirror", 1.1, 2), ("mirror", -0.1, 0), ("mirror", 1.5, 1)])
def test_wrap_modes_as_mitsuba_takes_them(bitmap, wrap, u, col):
    tex = bitmap(filter="nearest", wrap=wrap)
    np.testing.assert_allclose(evaluate(tex, np.array([[u, 0.1]], np.float32))[0], linear(0, col), atol=1e-7)


def test_a_scaled_uv_repeats_the_texture(bitmap):
    tex = bitmap(filter="nearest", scale=(2.0, 2.0))
    np.testing.assert_allclose(evaluate(tex, np.array([[0.55, 0.3]], np.float32))[0], linear(1, 0), atol=1e-7)


def test_checkerboard_cell_parity():
    tex = Checkerboard((1.0, 0.0, 0.0), (0.0, 0.0, 1.0), (4.0, 2.0))
    # u' = 4u, v' = 2v: colour0 where frac(u') > ½ equals frac(v') > ½.
    uv = np.array([[0.1, 0.1], [0.2, 0.1], [0.2, 0.3], [0.1, 0.3]], np.float32)
    np.testing.assert_array_equal(evaluate(tex, uv), [[1, 0, 0], [0, 0, 1], [1, 0, 0], [0, 0, 1]])


def test_a_scalar_read_from_a_texture_is_its_luminance(bitmap):
    tex = bitmap(filter="nearest")
    expected = linear(0, 1) @ np.array([0.212671, 0.715160, 0.072169])
    assert math.isclose(float(evaluate_scalar(tex, np.array([[0.5, 0.2]], np.float32))[0]), expected, rel_tol=1e-6)


# --- both renderers -------------------------------------------------------------------------------

FLOOR = {"type": "rectangle", "material": "m",
         "transform": [{"scale": 2.5}, {"rotate": [1.0, 0.0, 0.0], "angle": -90.0}, {"translate": [0.0, -1.0, 0.0]}]}


def mesh(shading):
    return {"type": "mesh", "material": "m", "shading": shading,
            "generate": {"kind": "uv_sphere", "rings": 12, "segments": 16, "radius": 1.0}}


@pytest.mark.parametrize("mode", ["RGB", "RGBA", "L"])
@pytest.mark.parametrize("objects", [None, [FLOOR], [mesh("phong")], [mesh("flat")], [mesh("gouraud")]],
                         ids=["sphere", "rectangle", "phong mesh", "flat mesh", "gouraud mesh"])
def test_native_equals_mitsuba_with_textures_on_every_field(tmp_path, mode, objects):
    rng = np.random.default_rng(7)
    planes = {"L": 1, "RGBA": 4, "RGB": 3}[mode]
    path = tmp_path / f"t.{mode}.png"
    write_png(path, rng.integers(0, 256, (5, 7, planes)), mode)
    s = scene({"Od": {"bitmap": str(path), "scale": [2.0, 1.0]},
               "kd": {"bitmap": str(path), "filter": "nearest", "wrap": "mirror"},
               # Scale 6 on a 12×16 uv sphere puts vertices and centroids exactly on cell boundaries.
               "ks": {"checkerboard": {"colour0": 0.9, "colour1": 0.1, "scale": [6.0, 6.0]}},
               "ki": {"checkerboard": {"colour0": [0.05, 0.0, 0.0], "colour1": [0.0, 0.0, 0.05]}}},
              objects)
    native, other = render_samples(s), render_mitsuba_samples(s)
    assert (native.labels[..., 0] == 0).mean() > 0.1
    c = compare_samples("texture", native, other, scene=s)
    assert c.passed, [x.describe() for x in c.failures]


def test_the_perspective_rasterizer_looks_textures_up_as_the_ray_caster():
    s = scene({"Od": {"checkerboard": {"colour0": [1.0, 0.2, 0.2], "colour1": [0.2, 0.2, 1.0],
                                       "scale": [8.0, 4.0]}}}, [mesh("phong")])
    a, b = render_samples(s, raster="perspective"), render_samples(s)
    same = (a.labels == b.labels).all(axis=-1)
    assert same.mean() > 0.999 and np.abs(a.samples - b.samples)[same].max() < 1e-5


# --- bad input ------------------------------------------------------------------------------------


@pytest.mark.parametrize("value, key, words", [
    ({"bitmap": "/no/such.png"}, "materials.m.Od.bitmap", "no such texture file"),
    ({"bitmap": "x.png", "checkerboard": {}}, "materials.m.Od", "exactly one of"),
    ({}, "materials.m.Od", "exactly one of"),
    ({"checkerboard": {"colour0": [1.0, 0.0]}}, "materials.m.Od.checkerboard.colour0", "3 numbers"),
    ({"checkerboard": {"scale": [0.0, 1.0]}}, "materials.m.Od.checkerboard.scale[0]", ""),
    ({"checkerboard": {"tile": 3}}, "materials.m.Od.checkerboard.tile", "unknown key"),
])
def test_bad_textures_are_one_error_naming_the_key(value, key, words):
    with pytest.raises(SceneError) as info:
        scene({"Od": value})
    assert info.value.key == key and words in str(info.value) and "\n" not in str(info.value), str(info.value)


def test_unreadable_and_unsupported_images_name_the_file(tmp_path):
    garbage = tmp_path / "g.png"
    garbage.write_bytes(b"not a png at all")
    deep = tmp_path / "d.png"
    png.from_array(np.zeros((2, 6), np.uint16), "RGB;16").save(str(deep))
    for path, words in ((garbage, "not a readable PNG"), (deep, "16-bit"), (tmp_path / "a.jpg", "no such")):
        with pytest.raises(SceneError) as info:
            scene({"Od": {"bitmap": str(path)}})
        assert str(path) in str(info.value) and words in str(info.value), str(info.value)


def test_a_texture_on_a_mesh_without_uvs_is_refused():
    obj = {"type": "mesh", "material": "m", "generate": {"kind": "icosphere", "subdivisions": 1}}
    with pytest.raises(SceneError, match=r"objects\[0\]\.material.*no uvs"):
        scene({"Od": {"checkerboard": {}}}, [obj])


def test_a_bitmap_is_shared_by_the_xml_export(tmp_path):
    import mitsuba as mi

    from phongref.mitsuba.render import render_mitsuba, set_variant
    from phongref.mitsuba.translate import translate
    from phongref.mitsuba.xml import write_xml

    path = tmp_path / "t.png"
    write_png(path, TEXELS)
    s = scene({"Od": {"bitmap": str(path)}})
    set_variant()
    (tmp_path / "out").mkdir()
    write_xml(tmp_path / "out" / "s.xml", translate(s))
    copied = tmp_path / "out" / "s.texture0.png"
    assert copied.read_bytes() == path.read_bytes()
    loaded = np.array(mi.render(mi.load_file(str(tmp_path / "out" / "s.xml")), spp=4, seed=0))
    assert np.abs(loaded - render_mitsuba(s)).max() == 0


def test_bitmap_dataclass_holds_linear_data(bitmap):
    tex = bitmap()
    assert isinstance(tex, Bitmap) and tex.data.dtype == np.float32 and tex.data.shape == (2, 3, 3)
    np.testing.assert_allclose(tex.data[1, 2], linear(1, 2), atol=1e-7)


@pytest.mark.parametrize("scale", [4.0, 10.0, 64.0])  # 64: 4096 texels per unit of uv, the bound
def test_a_finely_tiled_bitmap_still_agrees_with_mitsuba_within_its_scaled_threshold(scale):
    # The renderers' float32 uvs differ by ~1e-7; a bitmap at scale·W texels per unit of uv turns that
    # into up to ~1e-7·scale·W of a texel step: the threshold grows with it, and says so.
    from phongref.compare.thresholds import thresholds_for
    from phongref.scene.meshes import builtin_mesh_path

    wood = str(builtin_mesh_path("cube").parent.parent / "textures" / "wood.png")
    s = scene({"Od": {"bitmap": wood, "scale": [scale, scale]}},
              [{"type": "rectangle", "material": "m", "transform": [{"rotate": [1.0, 0.0, 0.0], "angle": -60.0}]}],
              size=(40, 30), spp=1)
    max_rel = next(t for t in thresholds_for("x", scene=s) if t.metric == "max_rel")
    assert max_rel.value == pytest.approx(3e-7 * 64 * scale) and "texels per unit of uv" in max_rel.reason
    c = compare_samples("tiled", render_samples(s), render_mitsuba_samples(s), scene=s)
    assert c.passed, [x.describe() for x in c.failures]
    assert c.metrics.max_rel > 1e-6  # it is a real, resolution-limited difference, not zero


def test_checkerboard_colours_above_one_reach_mitsuba_unbounded():
    s = scene({"ki": {"checkerboard": {"colour0": [5.0, 0.5, 0.5]}}, "kd": 0.0, "ks": 0.0}, size=(24, 18))
    c = compare_samples("bright", render_samples(s), render_mitsuba_samples(s), scene=s)
    assert c.passed and render_samples(s).samples.max() > 4.9


def test_a_rotation_axis_of_any_length_means_the_same_rotation_to_both_renderers():
    obj = {"type": "rectangle", "material": "m", "transform": [{"rotate": [0.0, 2.0, 2.0], "angle": 50.0}]}
    s = scene({}, [obj], size=(32, 24))
    assert s.objects[0].steps[0][1][0] == pytest.approx((0.0, 2 ** -0.5, 2 ** -0.5))
    c = compare_samples("axis", render_samples(s), render_mitsuba_samples(s), scene=s)
    assert c.passed, [x.describe() for x in c.failures]


def test_an_rgba_exr_texture_is_linear_rgb_with_alpha_ignored(tmp_path):
    import OpenEXR

    data = np.random.default_rng(3).uniform(0, 2, (3, 4, 4)).astype(np.float32)
    path = tmp_path / "t.exr"
    OpenEXR.File({"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}, {"RGBA": data}).write(str(path))
    tex = scene({"Od": {"bitmap": str(path), "filter": "nearest"}}).materials["m"].Od
    np.testing.assert_array_equal(tex.data, data[..., :3])  # linear: no decode


# --- issue 18: texel values held to the limits of the keys they feed; sizes float32 resolves -------


def write_exr(path, data):
    import OpenEXR

    OpenEXR.File({"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage},
                 {"RGB": np.asarray(data, np.float32)}).write(str(path))
    return path


def texels_with(value, row=1, col=2, channel=1, shape=(3, 4)):
    data = np.full((*shape, 3), 0.5, np.float32)
    data[row, col, channel] = value
    return data


@pytest.mark.parametrize("field, value, words", [
    ("Od", 3e38, "texel (row 1, column 2) green is 3e+38: must be <= 1e+06 (the limit of Od, texture or constant)"),
    ("Od", 1e30, "texel (row 1, column 2) green is 1e+30: must be <= 1e+06 (the limit of Od"),
    ("ki", 1.5e6, "texel (row 1, column 2) green is 1.5e+06: must be <= 1e+06 (the limit of ki"),
    ("kd", 1e7, "texel (row 1, column 2) green is 1e+07: must be <= 1e+06 (the limit of kd"),
    ("Os", float("nan"), "texel (row 1, column 2) green is nan: a texture's values must be finite"),
    ("ks", float("inf"), "texel (row 1, column 2) green is inf: a texture's values must be finite"),
    ("Od", -0.25, "texel (row 1, column 2) green is -0.25: must be >= 0"),
])
def test_exr_texels_beyond_their_keys_limits_are_refused_naming_the_texel(tmp_path, field, value, words):
    # An Od texture of 3e38 rendered 2355 inf pixels natively (a numpy overflow warning only) and
    # 2679 in Mitsuba; 1e30 rendered to 8e29 although a constant Od is limited to 1e6.
    path = write_exr(tmp_path / "t.exr", texels_with(value))
    with pytest.raises(SceneError) as info:
        scene({field: {"bitmap": str(path)}})
    message = str(info.value)
    assert info.value.key == f"materials.m.{field}.bitmap" and f"{path}: {words}" in message, message
    assert "\n" not in message


def test_exr_texels_at_the_limit_render_finite_in_both_renderers(tmp_path):
    import warnings

    path = write_exr(tmp_path / "t.exr", np.full((2, 2, 3), 1e6, np.float32))
    s = scene({"Od": {"bitmap": str(path)}, "kd": {"bitmap": str(path)}, "ks": 0.0}, size=(24, 18), spp=1)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no overflow on the way
        native = render_samples(s).samples
    assert np.isfinite(native).all() and np.isfinite(render_mitsuba_samples(s).samples).all()


@pytest.mark.parametrize("key", ["bump", "normal_map"])
def test_height_and_normal_map_texels_lie_in_zero_one(tmp_path, key):
    path = write_exr(tmp_path / "t.exr", texels_with(2.0, channel=2))
    value = {"bitmap": str(path), "scale": 0.1} if key == "bump" else {"bitmap": str(path)}
    with pytest.raises(SceneError) as info:
        scene({key: value})
    assert info.value.key == f"materials.m.{key}.bitmap" and "texel (row 1, column 2) blue is 2: must be <= 1" \
        in str(info.value), str(info.value)


def write_raw_png(path, width, height, rows=b""):
    import struct
    import zlib

    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    header = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)
    path.write_bytes(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header) + chunk(b"IDAT", zlib.compress(rows))
                     + chunk(b"IEND", b""))
    return path


@pytest.mark.parametrize("width, height", [(0, 4), (4, 0)])
def test_a_png_without_texels_is_refused_in_words(tmp_path, width, height):
    path = write_raw_png(tmp_path / "empty.png", width, height, b"\0" * max(width, height))
    with pytest.raises(SceneError) as info:
        scene({"Od": {"bitmap": str(path)}})
    assert f"{path}: a PNG of {width}x{height} texels: it holds none" in str(info.value), str(info.value)


def test_a_truncated_png_says_what_pypng_found(tmp_path):
    path = write_raw_png(tmp_path / "cut.png", 4, 4, b"\0" * 52)
    path.write_bytes(path.read_bytes()[:-30])
    with pytest.raises(SceneError) as info:
        scene({"Od": {"bitmap": str(path)}})
    assert "not a readable PNG image (FormatError: End of file" in str(info.value), str(info.value)


@pytest.mark.parametrize("value, key, words", [
    ({"checkerboard": {"scale": 101.0}}, "materials.m.Od.checkerboard.scale[0]", "must be <= 100, got 101"),
    ({"checkerboard": {"scale": [1.0, 1e6]}}, "materials.m.Od.checkerboard.scale[1]", "must be <= 100"),
])
def test_checkerboard_scales_beyond_float32s_cells_are_refused(value, key, words):
    # At 1e6 cells per unit of uv: 123 edge flips and SSIM 0.87 against Mitsuba.
    with pytest.raises(SceneError) as info:
        scene({"Od": value})
    assert info.value.key == key and words in str(info.value), str(info.value)


def test_bitmaps_beyond_4096_texels_per_unit_of_uv_are_refused(tmp_path):
    path = write_exr(tmp_path / "t.exr", np.full((4, 64, 3), 0.5))  # 64 wide: 64.1 x 64 texels
    assert scene({"Od": {"bitmap": str(path), "scale": [64.0, 1.0]}}).materials["m"].Od.scale == (64.0, 1.0)
    with pytest.raises(SceneError) as info:
        scene({"Od": {"bitmap": str(path), "scale": [64.1, 1.0]}})
    assert info.value.key == "materials.m.Od.scale" and "(64x4) at scale [64.1, 1] puts 4102.4 texels in a " \
        "unit of uv, more than the 4096" in str(info.value), str(info.value)
