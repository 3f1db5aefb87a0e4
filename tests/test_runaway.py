"""A runaway ray tree stops at once, and every allocation that grows with the input is guarded (issue 18).

The runaway scene: a glass ball (Fresnel: every hit spawns a reflected and a
refracted ray) inside a closed box of mirrors, ``max_depth = 64`` and
``min_weight = 0``, so nothing is dropped and the tree grows by about 1.2× per
depth until ``max_depth`` (~4e8 rays at 32×24). Memory is simulated small by
patching :func:`phongref.memory.available_bytes`, so no test needs a big machine.
"""

import hashlib
import re
import warnings
from collections import deque

import numpy as np
import pytest
import tomli_w
from PIL import Image

from phongref import memory, setups
from phongref.cli import main
from phongref.errors import PhongrefError, RenderError, SceneError
from phongref.native import whitted
from phongref.native.bake import BakeError, bake_normal_map
from phongref.native.raytree import MAX_DRAWN_RAYS, draw_tree, format_tree, ray_tree
from phongref.scene import load_scene, parse_scene

KEYS = ("render.max_depth = 64", "render.min_weight = 0")


def _mirror(steps):
    return {"type": "rectangle", "material": "mirror", "transform": [{"scale": [2.0, 2.0, 1.0]}, *steps]}


RUNAWAY = {
    "ambient": [0.1, 0.1, 0.1],
    "render": {"width": 32, "height": 24, "spp": 1, "integrator": "whitted", "max_depth": 64,
               "min_weight": 0.0},
    "camera": {"origin": [0.3, 0.2, 1.6], "target": [0.0, 0.0, 0.0], "up": [0.0, 1.0, 0.0], "fov": 70.0},
    "lights": [{"type": "point", "position": [0.5, 1.5, 0.5], "intensity": [1.0, 1.0, 1.0]}],
    "materials": {"mirror": {"ka": 0.2, "kd": 0.0, "kr": 1.0}, "glass": {"ior": 1.5, "fresnel": True}},
    "objects": [
        _mirror([{"translate": [0.0, 0.0, -2.0]}]),
        _mirror([{"rotate": [0.0, 1.0, 0.0], "angle": 180.0}, {"translate": [0.0, 0.0, 2.0]}]),
        _mirror([{"rotate": [0.0, 1.0, 0.0], "angle": 90.0}, {"translate": [-2.0, 0.0, 0.0]}]),
        _mirror([{"rotate": [0.0, 1.0, 0.0], "angle": -90.0}, {"translate": [2.0, 0.0, 0.0]}]),
        _mirror([{"rotate": [1.0, 0.0, 0.0], "angle": -90.0}, {"translate": [0.0, -2.0, 0.0]}]),
        _mirror([{"rotate": [1.0, 0.0, 0.0], "angle": 90.0}, {"translate": [0.0, 2.0, 0.0]}]),
        {"type": "sphere", "center": [0.0, 0.0, 0.0], "radius": 1.0, "material": "glass"},
    ],
}


def runaway_file(tmp_path, **render):
    data = {**RUNAWAY, "render": {**RUNAWAY["render"], **render}}
    path = tmp_path / "runaway.toml"
    path.write_text(tomli_w.dumps(data))
    return path


def run(argv, capsys):
    try:
        rc = main(argv)
    except SystemExit as exc:  # argparse
        rc = exc.code
    out = capsys.readouterr()
    return rc, out.out, out.err


def one_error_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1, lines
    assert lines[0].startswith("phongref: error: ") and "Traceback" not in err
    return lines[0]


def assert_names_the_tree(message: str, path) -> None:
    assert str(path) in message and all(key in message for key in KEYS), message
    assert "lower render.max_depth or raise render.min_weight" in message
    rays = int(re.search(r"grows? to ([\d ]+) rays", message).group(1).replace(" ", ""))
    assert rays > whitted.MIN_RAY_BUDGET


# --- the runaway tree -----------------------------------------------------------------------------

def test_runaway_native_render_is_refused_and_writes_nothing(tmp_path, capsys):
    scene = runaway_file(tmp_path)
    out = tmp_path / "out.png"
    out.write_bytes(b"an earlier render")
    rc, _, err = run(["render", str(scene), "-o", str(out)], capsys)
    assert rc == 2
    assert_names_the_tree(one_error_line(err), scene)
    assert out.read_bytes() == b"an earlier render"
    rc, _, err = run(["render", str(scene), "--terms", "-o", str(tmp_path / "terms")], capsys)
    assert rc == 2
    assert_names_the_tree(one_error_line(err), scene)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.png", "runaway.toml"]


@pytest.mark.slow
def test_runaway_is_refused_by_every_native_path(tmp_path):
    from phongref.native import render
    from phongref.native.pipeline import render_samples, render_terms

    path = runaway_file(tmp_path)
    scene = load_scene(path)
    for fn in (render, render_samples, render_terms, whitted.render_by_depth):
        with pytest.raises(RenderError) as info:
            fn(scene)
        assert_names_the_tree(str(info.value), path)


def test_runaway_is_refused_by_mitsuba(tmp_path):
    from phongref.mitsuba import variant as mv
    from phongref.mitsuba.render import render_mitsuba, render_mitsuba_samples

    # The llvm variant by name: scalar_rgb traces ~15 000 rays a second (its own, smaller test below).
    if mv.probe_variant(mv.FAST_VARIANT) is not None:
        pytest.skip(f"{mv.FAST_VARIANT} cannot render here")
    path = runaway_file(tmp_path)
    scene = load_scene(path)
    for fn in (render_mitsuba, render_mitsuba_samples):
        with pytest.raises(RenderError) as info:
            fn(scene, variant=mv.FAST_VARIANT)
        message = str(info.value)
        assert_names_the_tree(message, path)
        assert "Mitsuba could not render" not in message and "--width" not in message


@pytest.mark.slow
def test_runaway_is_refused_by_scalar_mitsuba(tmp_path, monkeypatch):
    from phongref.mitsuba.render import render_mitsuba

    # Scalar Mitsuba traces ~15 000 rays a second: a smaller budget keeps the test short.
    monkeypatch.setattr(whitted, "MIN_RAY_BUDGET", 20_000)
    path = runaway_file(tmp_path, width=4, height=3)
    with pytest.raises(RenderError) as info:
        render_mitsuba(load_scene(path), variant="scalar_rgb")
    message = str(info.value)
    assert str(path) in message and all(key in message for key in KEYS)
    assert "more than the 20 000 allowed" in message


@pytest.mark.slow
def test_runaway_compare_is_refused(tmp_path, capsys):
    scene = runaway_file(tmp_path)
    rc, _, err = run(["compare", str(scene)], capsys)
    assert rc == 2
    assert_names_the_tree(one_error_line(err), scene)


def test_runaway_raytree_is_refused_before_printing(tmp_path, capsys):
    scene = runaway_file(tmp_path)
    rc, out, err = run(["raytree", str(scene), "--pixel", "16", "12", "-o", str(tmp_path / "tree.svg")],
                       capsys)
    assert rc == 2 and out == ""
    assert_names_the_tree(one_error_line(err), scene)
    assert "1 camera sample" in err
    assert not (tmp_path / "tree.svg").exists()


def test_ray_budget_is_counted_exactly():
    # At the budget passes, one ray more is refused; a small batch has the floor.
    assert whitted.ray_budget(1) == whitted.MIN_RAY_BUDGET == 2**20
    samples = 2**15  # 64 per sample: 2**21, above the floor
    budget = whitted.ray_budget(samples)
    assert budget == 64 * samples
    whitted.check_ray_tree("s.toml", 64, 0.0, samples, 9, budget - 100, 100, 50, 0)
    with pytest.raises(RenderError) as info:
        whitted.check_ray_tree("s.toml", 64, 0.0, samples, 9, budget - 99, 100, 50, 0)
    message = str(info.value)
    assert message.startswith("s.toml: render.max_depth = 64, render.min_weight = 0: ")
    assert f"grow to {budget + 1:,} rays by depth 9".replace(",", " ") in message
    # Growing 2× per depth from depth 9 to 64: 100·(2 + 4 + … + 2⁵⁵) more.
    assert f"growing 2× per depth, it would reach about {budget + 1 + 100 * (2**56 - 2):.2g} by depth 64" \
        in message


def test_a_depth_that_does_not_fit_in_memory_is_refused(monkeypatch):
    monkeypatch.setattr(memory, "available_bytes", lambda: 50 * 2**20)
    whitted.check_ray_tree("s.toml", 5, 1e-4, 10, 3, 100, 50, 40, 2**20)  # 50 MiB: fits
    with pytest.raises(RenderError) as info:
        whitted.check_ray_tree("s.toml", 5, 1e-4, 10, 3, 100, 51, 40, 2**20)
    assert str(info.value) == ("s.toml: render.max_depth = 5, render.min_weight = 0.0001: depth 3 of the "
                               "ray trees (51 rays) needs about 51 MiB, more than the 50 MiB available: "
                               "lower render.max_depth or raise render.min_weight")


# --- the ray tree command: a big tree is cut with a count ------------------------------------------

def bfs(node):
    order, queue = [], deque([node])
    while queue:
        n = queue.popleft()
        order.append(n)
        queue.extend(n.children)
    return order


def test_a_big_ray_tree_is_cut_breadth_first_with_a_count(tmp_path):
    scene = parse_scene({**RUNAWAY, "render": {**RUNAWAY["render"], "max_depth": 9}}, "<runaway>")
    full = ray_tree(scene, 16, 12, max_rays=10**6)
    everything = bfs(full)
    assert len(everything) > 120 and full.omitted == 0
    cut = ray_tree(scene, 16, 12, max_rays=50)
    shown = bfs(cut)
    assert len(shown) == 50 and cut.omitted == len(everything) - 50
    assert [(n.kind, n.depth, n.hit) for n in shown] == [(n.kind, n.depth, n.hit) for n in everything[:50]]
    np.testing.assert_allclose(cut.total(), full.total(), rtol=1e-6)
    text = format_tree(cut)
    assert text.splitlines()[-1].startswith(f"… {len(everything) - 50} more rays not shown (they give ")
    assert format_tree(full).count(" ray (depth") == len(everything)  # a whole tree is printed whole


def test_a_big_ray_tree_is_drawn_cut(tmp_path):
    scene = parse_scene({**RUNAWAY, "render": {**RUNAWAY["render"], "max_depth": 12}}, "<runaway>")
    tree = ray_tree(scene, 16, 12)
    total = len(bfs(tree))
    assert total > MAX_DRAWN_RAYS
    draw_tree(tree, tmp_path / "tree.svg", "runaway")
    svg = (tmp_path / "tree.svg").read_text()
    assert svg.count("carries ") == MAX_DRAWN_RAYS
    assert f"… {total - MAX_DRAWN_RAYS} more rays not shown" in svg


# --- normal Whitted scenes are unchanged ------------------------------------------------------------

#: sha256 of the float32 bytes of native renders at 48×36, 4 spp, made before the ray budget existed.
SAVED = {
    "whitted_1980": "84b2e5ab57426132557bbd873974b9663148cc97d9e509ff9fe22501ba40c2fc",
    "whitted_tir": "0d905aa10f47fafb53068ee5ee74c4140b1100386e29d41c783b97904786269f",
}


def test_whitted_setups_render_as_before(monkeypatch):
    from phongref.native import render
    from phongref.native.pipeline import render_samples

    for name, saved in SAVED.items():
        scene = setups.load(name).with_render(width=48, height=36, spp=4)
        assert hashlib.sha256(render(scene, threads=1).tobytes()).hexdigest() == saved, name
        checked = render_samples(scene)
        with monkeypatch.context() as m:  # the same samples and labels with the checks switched off
            m.setattr(whitted, "check_ray_tree", lambda *args: None)
            unchecked = render_samples(scene)
        assert np.array_equal(checked.samples, unchecked.samples)
        assert np.array_equal(checked.labels, unchecked.labels)


# --- inputs that do not fit in memory are refused by name -------------------------------------------

def texture_scene(tmp_path, size, key="Od"):
    Image.fromarray(np.full((size, size), 128, np.uint8)).save(tmp_path / "big.png")
    value = {"bitmap": "big.png"} if key == "Od" else {"bitmap": "big.png", "scale": 0.01}
    data = {"render": {"width": 16, "height": 12},
            "camera": {"origin": [0.0, 2.0, 6.0], "target": [0.0, 0.3, 0.0], "up": [0.0, 1.0, 0.0]},
            "lights": [{"type": "point", "position": [-3.0, 5.0, 4.0], "intensity": [1.0, 1.0, 1.0]}],
            "materials": {"floor": {"kd": 0.7, key: value}},
            "objects": [{"type": "rectangle", "material": "floor",
                         "transform": [{"scale": 3.0}, {"rotate": [1.0, 0.0, 0.0], "angle": -90.0}]}]}
    path = tmp_path / "tex.toml"
    path.write_text(tomli_w.dumps(data))
    return path


@pytest.mark.parametrize("key", ["Od", "bump"])
def test_a_texture_that_cannot_fit_is_refused_by_name(key, tmp_path, monkeypatch, capsys):
    path = texture_scene(tmp_path, 2048, key)
    # A grey 8-bit PNG: 1 byte per texel read, 12 for the float32 RGB texture, 4 for the grey
    # looked up before it is repeated, 12 for the checks' temporaries.
    need = 2048 * 2048 * (1 + 12 + 4 + 12)
    assert memory.texture_read_bytes(2048, 2048, 1) == need
    monkeypatch.setattr(memory, "available_bytes", lambda: need - 1)
    with pytest.raises(SceneError) as info:
        load_scene(path)
    assert str(info.value) == (f"{path}: materials.floor.{key}.bitmap: {tmp_path / 'big.png'}: reading the "
                               f"2048x2048 texture needs about {memory.format_bytes(need)}, more than the "
                               f"{memory.format_bytes(need - 1)} available")
    out = tmp_path / "out.png"
    rc, _, err = run(["render", str(path), "-o", str(out)], capsys)
    assert rc == 2 and "big.png: reading the 2048x2048 texture" in one_error_line(err)
    assert not out.exists()
    monkeypatch.setattr(memory, "available_bytes", lambda: need)
    load_scene(path)


def test_mitsuba_names_the_texture_it_would_copy(tmp_path, monkeypatch, capsys):
    path = texture_scene(tmp_path, 4096)
    scene = load_scene(path)
    copy = 4096 * 4096 * memory.MITSUBA_BYTES_PER_TEXEL  # 512 MiB, more than the fixed 384
    monkeypatch.setattr(memory, "available_bytes", lambda: memory.MITSUBA_BASE_BYTES + copy // 2)
    from phongref.mitsuba.render import render_mitsuba

    with pytest.raises(PhongrefError) as info:
        render_mitsuba(scene)
    message = str(info.value)
    assert message.startswith(f"{path}: materials.floor.Od, the 4096x4096 texture {tmp_path / 'big.png'}: "
                              f"needs about {memory.format_bytes(copy)} in a Mitsuba render of 16×12")
    assert message.endswith("use a smaller texture")


def test_a_mesh_that_cannot_fit_is_refused_by_object(tmp_path, monkeypatch):
    from phongref.native import render

    scene = parse_scene({
        "render": {"width": 16, "height": 12},
        "camera": {"origin": [0.0, 0.0, 5.0], "target": [0.0, 0.0, 0.0], "up": [0.0, 1.0, 0.0]},
        "materials": {"m": {"kd": 0.7}},
        "objects": [{"type": "sphere", "center": [2.0, 0.0, 0.0], "radius": 0.5, "material": "m"},
                    {"type": "mesh", "material": "m", "generate": {"kind": "uv_sphere", "rings": 64,
                                                                  "segments": 128}}],
    }, "mesh.toml")
    triangles = len(scene.objects[1].faces)
    need = triangles * memory.NATIVE_BYTES_PER_TRIANGLE
    monkeypatch.setattr(memory, "available_bytes", lambda: need // 2)
    with pytest.raises(PhongrefError) as info:
        render(scene, threads=1)
    count = f"{triangles:,}".replace(",", " ")
    assert str(info.value).startswith(f"mesh.toml: objects[1], a mesh of {count} triangles (uv_sphere(")
    assert f"needs about {memory.format_bytes(need)} in a native render of 16×12" in str(info.value)
    assert str(info.value).endswith("use a coarser mesh")


def test_a_bake_size_that_cannot_fit_is_refused_naming_size(tmp_path, monkeypatch, capsys):
    quad = tmp_path / "quad.obj"
    quad.write_text("v -1 -1 0\nv 1 -1 0\nv 1 1 0\nv -1 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nvn 0 0 1\n"
                    "f 1/1/1 2/2/1 3/3/1\nf 1/1/1 3/3/1 4/4/1\n")
    need = memory.bake_bytes(8192, 8192, 2, 4)
    assert need > 8192 * 8192 * memory.BAKE_BYTES_PER_TEXEL
    monkeypatch.setattr(memory, "available_bytes", lambda: need - 1)
    out = tmp_path / "normal.png"
    rc, _, err = run(["bake", str(quad), str(quad), "--size", "8192", "-o", str(out)], capsys)
    assert rc == 2
    line = one_error_line(err)
    assert line == (f"phongref: error: --size 8192x8192: baking a normal map of 67 108 864 texels from 2 "
                    f"triangles needs about {memory.format_bytes(need)}, more than the "
                    f"{memory.format_bytes(need - 1)} available")
    assert not out.exists()
    from phongref.scene import meshes

    mesh = meshes.load_mesh(quad)
    monkeypatch.setattr(memory, "available_bytes", lambda: memory.bake_bytes(8192, 4096, 2, 4) - 1)
    with pytest.raises(BakeError, match=r"^--size 8192x4096: "):
        bake_normal_map(mesh, mesh, (8192, 4096))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert bake_normal_map(mesh, mesh, 64).hit.all()  # a small map still fits
