"""Misuse never breaks anything (issue 7): each class of misuse gives one line, exit 2, and
leaves every file that is not phongref's own alone."""

import copy
import dataclasses
import json
import os
import re
import signal
import stat
import subprocess
import sys
import time
import warnings
from pathlib import Path

import numpy as np
import pytest
import tomli_w
from test_validation import BASE, write

from phongref import SceneError, load_scene, memory, parse_scene
from phongref.cli import main
from phongref.mitsuba import variant as mv
from phongref.report import publish
from phongref.text import printable

CLI = [sys.executable, "-m", "phongref.cli"]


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


def page_links_exist(out: Path) -> list[str]:
    page = (out / "index.html").read_text()
    links = re.findall(r'(?:src|data-a|data-b|href)="([^"#]+)"', page)
    assert links
    missing = [s for s in links if not s.startswith(("http:", "https:")) and not (out / s).is_file()]
    assert not missing, missing
    return links


def dead_pid() -> int:
    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait()
    return proc.pid


# --- 1, 2: concurrent runs; never delete what phongref did not create ------------------------


def test_two_concurrent_reports_leave_a_complete_page(tmp_path):
    out = tmp_path / "rep"
    (out / "run-experiments").mkdir(parents=True)
    (out / "run-experiments" / "notes.txt").write_text("mine")
    procs = []
    # The first run is the longer one: the second publishes (and cleans up) while it builds.
    for names in (["emissive", "ambient", "diffuse", "depth_cue", "shadows", "multiple_lights"],
                  ["emissive"]):
        procs.append(subprocess.Popen(CLI + ["report", "-o", str(out), *names, "--no-gallery"],
                                      stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True))
        # Start the second run while the first is building (its marked run folder exists).
        deadline = time.monotonic() + 300
        while not list(out.glob("run-2*")) and procs[0].poll() is None and time.monotonic() < deadline:
            time.sleep(0.01)
    assert procs[0].poll() is None or procs[0].returncode == 0
    results = [p.communicate(timeout=600) for p in procs]
    for p, (_, err) in zip(procs, results, strict=True):
        assert p.returncode == 0, err
    page_links_exist(out)
    runs = [d for d in out.glob("run-*") if (d / publish.RUN_MARKER).is_file()]
    assert len(runs) == 1  # the loser's published run is gone, the winner's stays
    assert (out / "run-experiments" / "notes.txt").read_text() == "mine"


def marker(state, pid, host=None):
    return {"phongref": "run", "state": state, "pid": pid, "start": publish._process_start(pid),
            "host": host or publish.platform.node(), "created": "then"}


def test_cleanup_removes_only_dead_or_superseded_marked_runs(tmp_path, capsys):
    out = tmp_path / "rep"
    assert run(["report", "-o", str(out), "emissive", "--no-gallery"], capsys)[0] == 0
    (first,) = out.glob("run-2*")
    sleeper = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        folders = {
            "run-user": None,  # the user's own: no marker
            "run-dead": marker("building", dead_pid()),
            "run-live": marker("building", sleeper.pid),
            "run-elsewhere": marker("building", dead_pid(), host="another-machine"),
            "run-garbage": "not json",
        }
        for name, content in folders.items():
            (out / name).mkdir()
            (out / name / "file.png").write_text("x")
            if content is not None:
                (out / name / publish.RUN_MARKER).write_text(
                    content if isinstance(content, str) else json.dumps(content))
        assert run(["report", "-o", str(out), "emissive", "--no-gallery"], capsys)[0] == 0
    finally:
        sleeper.kill()
        sleeper.wait()
    left = {d.name for d in out.iterdir() if d.is_dir()}
    assert not first.exists()  # published, superseded
    assert "run-dead" not in left  # building, its process is gone
    assert {"run-user", "run-live", "run-elsewhere", "run-garbage"} <= left
    page_links_exist(out)


def test_foreign_index_is_never_overwritten(tmp_path, capsys):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "index.html").write_text("<p>my own page</p>")
    rc, _, err = run(["report", "-o", str(out), "emissive", "--no-gallery"], capsys)
    assert rc == 2
    line = one_error_line(err)
    assert str(out / "index.html") in line and "not written by phongref" in line
    assert (out / "index.html").read_text() == "<p>my own page</p>"
    assert sorted(p.name for p in out.iterdir()) == ["index.html"]  # nothing added, not even a lock


def test_gallery_and_report_do_not_replace_each_other(tmp_path, capsys):
    report_dir, gallery_dir = tmp_path / "r", tmp_path / "g"
    assert run(["report", "-o", str(report_dir), "emissive", "--no-gallery"], capsys)[0] == 0
    assert run(["gallery", "kd", "-o", str(gallery_dir), "--size", "8", "--spp", "1"], capsys)[0] == 0
    report_page = (report_dir / "index.html").read_text()
    rc, _, err = run(["gallery", "kd", "-o", str(report_dir), "--size", "8", "--spp", "1"], capsys)
    assert rc == 2 and "holds a phongref report, not a gallery" in one_error_line(err)
    assert (report_dir / "index.html").read_text() == report_page
    rc, _, err = run(["report", "-o", str(gallery_dir), "emissive", "--no-gallery"], capsys)
    assert rc == 2 and "holds a phongref gallery, not a report" in one_error_line(err)
    page_links_exist(report_dir)
    page_links_exist(gallery_dir)


def test_a_broken_folder_marker_is_refused(tmp_path, capsys):
    out = tmp_path / "r"
    out.mkdir()
    (out / publish.FOLDER_MARKER).write_text("[1, 2")
    rc, _, err = run(["report", "-o", str(out), "emissive", "--no-gallery"], capsys)
    assert rc == 2 and "unreadable phongref marker" in one_error_line(err)


# --- 3: sizes and memory --------------------------------------------------------------------


def test_huge_width_in_a_file(tmp_path):
    path = tmp_path / "wide.toml"
    path.write_text(tomli_w.dumps(BASE).replace("width = 16", "width = 99999999999999999999999"))
    with pytest.raises(SceneError, match=r"render.width: must be <= 16384, got 99999999999999999999999"):
        load_scene(path)


def test_integer_too_long_for_python(tmp_path):
    path = tmp_path / "long.toml"
    path.write_text(tomli_w.dumps(BASE).replace("width = 16", "width = " + "9" * 5000))
    with pytest.raises(SceneError, match="cannot be parsed"):
        load_scene(path)
    with pytest.raises(SceneError, match=r"render.width: must be <= 16384, got an integer of about"):
        parse_scene({**BASE, "render": {"width": 10**5000}})
    with pytest.raises(SceneError, match=r"radius: must be finite, got an integer of about"):
        parse_scene({**BASE, "objects": [{**BASE["objects"][0], "radius": 10**400}]})


@pytest.mark.parametrize("flags, words", [
    (["--width", "100000", "--height", "100000"], "--width: must be <= 16384, got 100000"),
    (["--height", "16385"], "--height: must be <= 16384"),
    (["--width", "0"], "--width: must be >= 1"),
])
def test_huge_size_flags(flags, words, tmp_path, capsys):
    rc, _, err = run(["render", "phong", "-o", str(tmp_path / "x.png"), *flags], capsys)
    assert rc == 2 and words in one_error_line(err)


@pytest.mark.parametrize("renderer", ["native", "mitsuba"])
def test_render_that_does_not_fit_is_refused_before_allocating(renderer, tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(memory, "available_bytes", lambda: 2**30)
    rc, _, err = run(["render", "phong", "-o", str(tmp_path / "x.exr"), "--renderer", renderer,
                      "--width", "16384", "--height", "16384"], capsys)
    assert rc == 2
    line = one_error_line(err)
    assert "16384×16384" in line and "GiB, more than the 1.0 GiB available" in line
    assert not (tmp_path / "x.exr").exists()


def test_memory_estimates(monkeypatch):
    assert 2**20 < memory.available_bytes() < 2**50
    small, big = memory.native_render_bytes(64, 64, 1), memory.native_render_bytes(4096, 4096, 16)
    assert small < 2**30 and big > 4096 * 4096 * 12
    # Mitsuba keeps the film, not the samples (see phongref.memory).
    assert memory.mitsuba_render_bytes(512, 512, 16) == memory.mitsuba_render_bytes(512, 512, 1)
    monkeypatch.setattr(memory, "available_bytes", lambda: 3 * 2**29)
    memory.require_memory(3 * 2**29, "just fits")
    with pytest.raises(memory.PhongrefError) as info:
        memory.require_memory(2**40, "the thing")
    assert str(info.value) == "the thing needs about 1024.0 GiB, more than the 1.5 GiB available"


def test_memory_error_is_one_line(tmp_path, monkeypatch, capsys):
    import phongref.native

    def no_memory(*args, **kwargs):
        raise MemoryError

    monkeypatch.setattr(phongref.native, "render", no_memory)
    rc, _, err = run(["render", "phong", "-o", str(tmp_path / "x.png")], capsys)
    assert rc == 2 and "out of memory" in one_error_line(err)


def test_large_png_is_written_in_bands(tmp_path, monkeypatch):
    from PIL import Image

    from phongref import image

    monkeypatch.setattr(image, "PNG_BAND_PIXELS", 100)
    pixels = np.random.default_rng(1).random((37, 23, 3)).astype(np.float32) * 1.2
    for encoding in image.ENCODINGS:
        image.write_png(tmp_path / "b.png", pixels, encoding)
        expected = image.to_uint8(image.to_display(pixels, encoding))
        assert (np.asarray(Image.open(tmp_path / "b.png")) == expected).all()


# --- 4: no traceback ever -------------------------------------------------------------------


def test_material_ids_are_safe_and_unique():
    from phongref.mitsuba.translate import material_id

    names = ["a.b", "a b", "ü", "a_b", "a__b", "a_2e_b", "a_2e__b", "", "_", "x\ny", "\u202e", "mat", "x_",
             "glow_red", "日本"]
    ids = [material_id(n) for n in names]
    assert len(set(ids)) == len(ids)
    assert all(re.fullmatch(r"[A-Za-z][A-Za-z0-9_]*", i) for i in ids)
    assert material_id("glow_red") == "mat_glow_red"  # plain names keep their ids (stored references)


def test_odd_material_names_render_with_mitsuba_and_export(tmp_path):
    import mitsuba as mi

    from phongref.mitsuba import render_mitsuba, set_variant
    from phongref.mitsuba.translate import translate
    from phongref.mitsuba.xml import write_xml
    from phongref.native import render

    names = ["a.b", "a b", "ü", "a_2e_b"]
    scene = parse_scene({
        "render": {"width": 32, "height": 8},
        "camera": {"origin": [0.0, 0.0, 9.0], "target": [0.0, 0.0, 0.0], "up": [0.0, 1.0, 0.0], "fov": 50.0},
        "lights": [{"type": "point", "position": [1.0, 1.0, 5.0], "intensity": 1.0}],
        "materials": {n: {"kd": 0.2 + 0.2 * i} for i, n in enumerate(names)},
        "objects": [{"type": "sphere", "center": [-3.0 + 2.0 * i, 0.0, 0.0], "radius": 0.9, "material": n}
                    for i, n in enumerate(names)],
    })
    native, mitsuba = render(scene), render_mitsuba(scene)
    assert np.abs(native - mitsuba).max() <= 1e-5 * native.max()
    path = tmp_path / "odd.xml"
    write_xml(path, translate(scene))
    set_variant()
    from_xml = np.array(mi.render(mi.load_file(str(path)), spp=1), dtype=np.float32)
    assert np.array_equal(from_xml, mitsuba)


def test_deeply_nested_toml(tmp_path):
    path = tmp_path / "deep.toml"
    path.write_text(tomli_w.dumps(BASE) + "deep = " + "[" * 500 + "]" * 500 + "\n")
    with pytest.raises(SceneError, match="nested too deeply"):
        load_scene(path)
    path.write_text("deep = " + "{a = " * 500 + "1" + "}" * 500 + "\n")
    with pytest.raises(SceneError, match="nested too deeply"):
        load_scene(path)


def test_scene_that_is_not_a_regular_file(tmp_path):
    with pytest.raises(SceneError, match="not a regular file"):
        load_scene("/dev/zero")
    with pytest.raises(SceneError, match="a directory"):
        load_scene(tmp_path)
    huge = tmp_path / "huge.toml"
    with huge.open("wb") as f:
        f.truncate(17 * 2**20)  # sparse: costs no disk
    with pytest.raises(SceneError, match="must be at most 16 MiB"):
        load_scene(huge)


def test_a_fifo_scene_does_not_block(tmp_path):
    fifo = tmp_path / "scene.toml"
    os.mkfifo(fifo)
    proc = subprocess.run(CLI + ["render", str(fifo), "-o", str(tmp_path / "x.png")],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert "not a regular file" in one_error_line(proc.stderr)


@pytest.mark.parametrize("content", ["[]", '{"k": 3}', '"text"', "null", "[" * 5000, "KEY3", "KEYBAD"])
def test_probe_cache_of_the_wrong_shape_heals(content, tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    monkeypatch.delenv(mv.ENV_VARIANT, raising=False)
    probes = []
    monkeypatch.setattr(mv, "_run_probe", lambda variant: probes.append(variant))  # renders: None
    key = mv._cache_key(mv.FAST_VARIANT)
    content = {"KEY3": json.dumps({key: 3}), "KEYBAD": json.dumps({key: {"variant": 1}})}.get(content, content)
    cache = mv._cache_file()
    cache.parent.mkdir(parents=True)
    cache.write_text(content)
    mv.probe_variant.cache_clear()
    try:
        assert mv.probe_variant(mv.FAST_VARIANT) is None
        assert probes == [mv.FAST_VARIANT]
        assert json.loads(cache.read_text()) == {key: {"variant": mv.FAST_VARIANT, "refused": None}}
        mv.probe_variant.cache_clear()
        assert mv.probe_variant(mv.FAST_VARIANT) is None and len(probes) == 1  # healed: read back
    finally:
        mv.probe_variant.cache_clear()


def test_an_interrupted_probe_is_not_cached_as_a_refusal(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    monkeypatch.setattr(mv.subprocess, "run", lambda *a, **k: subprocess.CompletedProcess(
        a, -signal.SIGINT, "", "Traceback ...\nKeyboardInterrupt\n"))
    mv.probe_variant.cache_clear()
    try:
        with pytest.raises(KeyboardInterrupt):
            mv.probe_variant(mv.FAST_VARIANT)
    finally:
        mv.probe_variant.cache_clear()
    assert not mv._cache_file().exists()


def test_start_up_imports_nothing_heavy():
    code = ("import sys, phongref, phongref.cli; "
            "print(sorted(m for m in ('numpy', 'rich', 'colour', 'mitsuba', 'PIL') if m in sys.modules))")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert proc.stdout.strip() == "[]"
    from phongref import (  # noqa: F401 - the lazy names still import
        PhongrefError,
        RenderError,
        Scene,
        SceneError,
        load_scene,
        parse_scene,
        render,
    )

    assert callable(render) and Scene.__name__ == "Scene"


def wait_until_loaded(proc, library, timeout=120.0):
    """Block until ``proc`` has mapped a shared library whose path holds ``library``."""
    maps = Path(f"/proc/{proc.pid}/maps")
    deadline = time.monotonic() + timeout
    while proc.poll() is None and time.monotonic() < deadline:
        try:
            if library in maps.read_text():
                return
        except OSError:
            pass
        time.sleep(0.001)


# Python may be interrupted inside its own start-up (site's .pth files, ~30 ms here, more on a
# busy machine), before any phongref code runs: that window is not phongref's to close. So the
# signal goes in once the process loads a library of phongref's imports: numpy's core (inside
# main), matplotlib's ft2font (which colour-science imports; a cut-short import of it used to
# abort the process at exit), drjit's core; or a while later, while rendering.
@pytest.mark.skipif(not Path("/proc/self/maps").exists(), reason="needs /proc to see the imports")
@pytest.mark.parametrize("library, after, renderer", [
    ("_multiarray_umath", 0.0, "native"),
    ("ft2font", 0.0, "native"),
    ("kiwisolver", 0.0, "native"),
    ("libdrjit-core", 0.0, "mitsuba"),
    ("_multiarray_umath", 0.3, "native"),
    ("_multiarray_umath", 2.5, "native"),
])
def test_ctrl_c_is_one_line(library, after, renderer, tmp_path):
    proc = subprocess.Popen(CLI + ["render", "phong", "-o", str(tmp_path / "x.png"), "--renderer", renderer,
                                   "--width", "2000", "--height", "2000"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    wait_until_loaded(proc, library)
    time.sleep(after)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert "Traceback" not in err and "KeyboardInterrupt" not in err and "Fatal" not in err, err
    if proc.returncode != 0:  # 0 only if it finished first
        assert proc.returncode == 130 and err.strip().splitlines()[-1] == "phongref: interrupted", err
    assert not list(tmp_path.glob(".x.*"))  # no temporary file left


def test_deferred_interrupts_hold_ctrl_c_until_the_block_ends():
    from phongref.interrupts import deferred_interrupts

    done = []
    with pytest.raises(KeyboardInterrupt):
        with deferred_interrupts():
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.05)  # the handler has run by now: it only took note
            done.append(True)
    assert done == [True] and signal.getsignal(signal.SIGINT) is signal.default_int_handler
    with deferred_interrupts():  # nothing came: nothing raised
        pass


def test_interrupt_at_any_point_in_main(monkeypatch, capsys):
    import phongref.cli as cli

    def interrupted(argv=None):
        raise KeyboardInterrupt

    monkeypatch.setattr(cli, "build_parser", interrupted)  # i.e. before any command runs
    rc, _, err = run(["list"], capsys)
    assert rc == 130 and err == "phongref: interrupted\n"


# --- 5: values beyond float32 -------------------------------------------------------------------

RECT = {"type": "rectangle", "material": "m"}

# (id, key path, value at the bound (valid), value beyond it, key in message, words)
BOUNDS = [
    ("origin", ["camera", "origin"], [0.0, 0.0, 1e6], [0.0, 0.0, 1e30], "camera.origin[2]", "<= 1e+06"),
    ("origin-neg", ["camera", "origin"], [-1e6, 0.0, 5.0], [-1.1e6, 0.0, 5.0], "camera.origin[0]", ">= -1e+06"),
    ("target", ["camera", "target"], [0.0, 0.0, 5.0 - 1e-6], [0.0, 0.0, 5.0 - 1e-7], "camera.target", "at least 1e-06"),
    ("up", ["camera", "up"], [0.0, 1e-6, 0.0], [0.0, 1e-7, 0.0], "camera.up", "length of at least 1e-06"),
    ("up-huge", ["camera", "up"], [0.0, 1e6, 0.0], [0.0, 1e300, 0.0], "camera.up[1]", "<= 1e+06"),
    ("centre", ["objects", 0, "center"], [0.0, 0.0, -1e6], [0.0, 0.0, -2e6], "objects[0].center[2]", ">= -1e+06"),
    ("radius", ["objects", 0, "radius"], 1e6, 1e300, "objects[0].radius", "<= 1e+06"),
    ("radius-small", ["objects", 0, "radius"], 1e-6, 1e-7, "objects[0].radius", ">= 1e-06"),
    ("light-position", ["lights", 0, "position"], [1e6, 1.0, 5.0], [1e30, 1.0, 5.0], "lights[0].position[0]", "<= 1e+06"),
    ("intensity", ["lights", 0, "intensity"], [1e6, 1.0, 1.0], [1e300, 1.0, 1.0], "lights[0].intensity[0]", "<= 1e+06"),
    ("intensity-grey", ["lights", 0, "intensity"], 1e6, 1.5e6, "lights[0].intensity[0]", "<= 1e+06"),
    ("attenuation", ["lights", 0, "attenuation"], [1e6, 0.0, 1e-6], [1e7, 0.0, 0.0], "lights[0].attenuation[0]", "<= 1e+06"),
    ("attenuation-small", ["lights", 0, "attenuation"], [1e-300, 0.0, 1e-6], [1e-7, 1e-300, 1e-7], "lights[0].attenuation", "largest of c1, c2, c3 must be >= 1e-06"),
    ("direction", ["lights", 0], {"type": "directional", "direction": [0.0, 0.0, -1e-6], "intensity": 1.0},
     {"type": "directional", "direction": [0.0, 0.0, -1e-7], "intensity": 1.0}, "lights[0].direction", "at least 1e-06"),
    ("ambient", ["ambient"], 1e6, [0.0, 2e6, 0.0], "ambient[1]", "<= 1e+06"),
    ("background", ["render", "background"], [1e6, 0.0, 0.0], [1e7, 0.0, 0.0], "render.background[0]", "<= 1e+06"),
    ("ki", ["materials", "m", "ki"], [0.0, 0.0, 1e6], [0.0, 0.0, 1e300], "materials.m.ki[2]", "<= 1e+06"),
    ("Od", ["materials", "m", "Od"], [1e6, 1.0, 1.0], [1e7, 1.0, 1.0], "materials.m.Od[0]", "<= 1e+06"),
    ("Os", ["materials", "m", "Os"], [1e6, 1.0, 1.0], [1e7, 1.0, 1.0], "materials.m.Os[0]", "<= 1e+06"),
    ("ka", ["materials", "m", "ka"], 1e6, 1.0000001e6, "materials.m.ka", "<= 1e+06"),
    ("kd", ["materials", "m", "kd"], 1e6, 1e7, "materials.m.kd", "<= 1e+06"),
    ("ks", ["materials", "m", "ks"], 1e6, 1e7, "materials.m.ks", "<= 1e+06"),
    ("n", ["materials", "m", "n"], 1e6, 1.1e6, "materials.m.n", "<= 1e+06"),
    ("n-small", ["materials", "m", "n"], 1e-6, 1e-320, "materials.m.n", ">= 1e-06"),
    ("depth-cue-colour", ["depth_cue"], {"colour": 1e6, "near": 1.0, "far": 9.0},
     {"colour": [1e7, 0.0, 0.0], "near": 1.0, "far": 9.0}, "depth_cue.colour[0]", "<= 1e+06"),
    ("depth-cue-far", ["depth_cue"], {"colour": 0.5, "near": 1.0, "far": 1e6},
     {"colour": 0.5, "near": 1.0, "far": 1e30}, "depth_cue.far", "<= 1e+06"),
    ("depth-cue-span", ["depth_cue"], {"colour": 0.5, "near": 1.0, "far": 1.0 + 2e-6},
     {"colour": 0.5, "near": 1.0, "far": 1.0 + 1e-7}, "depth_cue.far", "by at least 1e-06"),
    ("scale", ["objects", 0], {**RECT, "transform": [{"scale": 1e-6}]},
     {**RECT, "transform": [{"scale": 1e-320}]}, "objects[0].transform[0].scale[0]", "at least 1e-06 in magnitude"),
    ("scale-big", ["objects", 0], {**RECT, "transform": [{"scale": [1e6, -1e6, 1.0]}]},
     {**RECT, "transform": [{"scale": [1e6, -1e7, 1.0]}]}, "objects[0].transform[0].scale[1]", ">= -1e+06"),
    ("translate", ["objects", 0], {**RECT, "transform": [{"translate": [0.0, 0.0, -1e6]}]},
     {**RECT, "transform": [{"translate": [0.0, 0.0, -1e30]}]}, "objects[0].transform[0].translate[2]", ">= -1e+06"),
    ("rotate-axis", ["objects", 0], {**RECT, "transform": [{"rotate": [1e-6, 0.0, 0.0], "angle": 10.0}]},
     {**RECT, "transform": [{"rotate": [1e-7, 0.0, 0.0], "angle": 10.0}]}, "objects[0].transform[0].rotate", "at least 1e-06"),
    ("angle", ["objects", 0], {**RECT, "transform": [{"rotate": [1.0, 0.0, 0.0], "angle": 1e6}]},
     {**RECT, "transform": [{"rotate": [1.0, 0.0, 0.0], "angle": 1e300}]}, "objects[0].transform[0].angle", "<= 1e+06"),
    ("composed-grow", ["objects", 0], {**RECT, "transform": [{"scale": 1e3}, {"scale": 1e3}]},
     {**RECT, "transform": [{"scale": 1e6}, {"scale": 1e6}]}, "objects[0].transform", "scale by 1e+12"),
    ("composed-move", ["objects", 0], {**RECT, "transform": [{"translate": [5e5, 0.0, 0.0]}] * 2},
     {**RECT, "transform": [{"translate": [1e6, 0.0, 0.0]}] * 2}, "objects[0].transform", "move by 2e+06"),
    ("composed-shrink", ["objects", 0], {**RECT, "transform": [{"scale": 1e-3}, {"scale": 1e-3}]},
     {**RECT, "transform": [{"scale": 1e-6}, {"scale": 1e-6}]}, "objects[0].transform", "shrink an axis to 1e-12"),
]


def with_value(keys, value):
    data = copy.deepcopy(BASE)
    node = data
    for k in keys[:-1]:
        node = node[k]
    node[keys[-1]] = value
    return data


@pytest.mark.parametrize("case", BOUNDS, ids=[c[0] for c in BOUNDS])
def test_beyond_float32_is_refused_naming_the_key(case, tmp_path):
    _, keys, _, beyond, key, words = case
    path = write(tmp_path, with_value(keys, beyond))
    with pytest.raises(SceneError) as info:
        load_scene(path)
    assert info.value.key == key and words in info.value.problem, str(info.value)


@pytest.mark.parametrize("case", BOUNDS, ids=[c[0] for c in BOUNDS])
def test_at_the_bound_renders_finite_without_warnings(case, tmp_path):
    from phongref.native import render

    _, keys, at_bound, _, _, _ = case
    scene = load_scene(write(tmp_path, with_value(keys, at_bound)))
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a numpy overflow or invalid-value warning fails
        image = render(scene)
    assert np.isfinite(image).all()


def test_every_radiometric_value_at_its_bound_at_once():
    from phongref.mitsuba import render_mitsuba
    from phongref.native import render

    data = copy.deepcopy(BASE)
    data["ambient"] = data["render"]["background"] = 1e6
    data["lights"] = [{"type": "point", "position": [1.0, 1.0, 5.0], "intensity": 1e6,
                       "attenuation": "inverse_square"}] * 8
    data["materials"]["m"] = {"ki": 1e6, "ka": 1e6, "kd": 1e6, "ks": 1e6, "n": 1e6, "Od": 1e6, "Os": 1e6}
    data["depth_cue"] = {"colour": 1e6, "near": 0.0, "far": 1e6}
    scene = parse_scene(data)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        native = render(scene)
    mitsuba = render_mitsuba(scene)
    assert np.isfinite(native).all() and np.isfinite(mitsuba).all()
    assert np.abs(native - mitsuba).max() <= 1e-5 * native.max()


def test_at_the_bounds_mitsuba_agrees_it_is_finite(tmp_path):
    from phongref.mitsuba import render_mitsuba

    for case in BOUNDS:
        scene = load_scene(write(tmp_path, with_value(case[1], case[2])))
        assert np.isfinite(render_mitsuba(scene)).all(), case[0]


# --- 6: messages say what the user did ------------------------------------------------------


@pytest.mark.parametrize("argv, words", [
    (["render", "phong", "-o", "x.png", "--spp", "3"], "--spp: must be a perfect square"),
    (["render", "--all", "-o", "out", "--spp", "8"], "--spp: must be a perfect square"),
    (["compare", "phong", "--against", "mitsuba", "--spp", "3"], "--spp: must be a perfect square"),
    (["gallery", "kd", "-o", "g", "--spp", "3"], "--spp: must be a perfect square"),
    (["gallery", "kd", "-o", "g", "--size", "20000"], "--size: must be <= 16384"),
    (["render", "phong", "-o", "x.exr", "--encoding", "linear"], "--encoding: applies to PNG output only"),
])
def test_bad_flags_are_blamed_on_the_flag(argv, words, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    rc, _, err = run(argv, capsys)
    line = one_error_line(err)
    assert rc == 2 and line.startswith(f"phongref: error: {words}"), line
    assert ".toml" not in line and "<gallery" not in line
    assert not list(tmp_path.iterdir())


def test_encoding_still_applies_to_png_and_all(tmp_path, capsys):
    assert run(["render", "emissive", "-o", str(tmp_path / "a.png"), "--encoding", "linear"], capsys)[0] == 0
    assert run(["render", "emissive", "-o", str(tmp_path / "a.exr")], capsys)[0] == 0


def test_unwritable_output_names_the_users_path(capsys):
    rc, _, err = run(["render", "emissive", "-o", "/proc/x.png"], capsys)
    line = one_error_line(err)
    assert rc == 2 and line.startswith("phongref: error: /proc/x.png: ") and "/proc/.x." not in line


def test_names_with_control_characters_stay_one_line(tmp_path, capsys):
    name = tmp_path / "a\nb\x1b[31m\u202eevil.toml"
    data = copy.deepcopy(BASE)
    data["materials"] = {"m": {"kd": 0.5}, "x\ny": {"kd": -1.0}}
    name.write_text(tomli_w.dumps(data))
    rc, _, err = run(["render", str(name), "-o", str(tmp_path / "x.png")], capsys)
    line = one_error_line(err)
    assert rc == 2 and "a\\nb\\x1b[31m\\u202eevil.toml" in line and "materials.x\\ny.kd" in line
    assert "\x1b" not in line and "\u202e" not in line


def test_list_and_warnings_escape_user_text(monkeypatch, capsys):
    from phongref import setups
    from phongref.cli import _format_warning

    real = setups.load
    monkeypatch.setattr(setups, "load", lambda name: dataclasses.replace(
        real(name), description="two\nlines \u202e"))
    rc, out, _ = run(["list"], capsys)
    assert rc == 0 and len(out.splitlines()) == len(setups.names())
    assert "two\\nlines \\u202e" in out
    assert _format_warning("a\nb", UserWarning, "f", 1) == "phongref: warning: a\\nb\n"


def test_progress_bar_shows_names_as_plain_text(monkeypatch, capsys):
    from phongref.progress import progress_bar

    monkeypatch.setenv("TTY_COMPATIBLE", "1")  # rich draws the bar as on a terminal
    for item in ("[bold red]x.toml", "esc\x1b[2J"):
        with progress_bar("rendering [bold red]x", 1) as advance:
            advance(item)
    err = capsys.readouterr().err
    assert "rendering [bold red]x" in err and "[bold red]x.toml" in err and "esc\\x1b[2J" in err


def test_printable():
    assert printable("plain ü 日本") == "plain ü 日本"
    assert printable("a\nb\tc\rd\x00\x7f\u202e\u200b\U000e0001") == "a\\nb\\tc\\rd\\x00\\x7f\\u202e\\u200b\\U000e0001"
    tricky = "x\n\u202e\x1b"
    assert printable(printable(tricky)) == printable(tricky) and printable(tricky).isprintable()


# --- 7: references, doctor, pipes -----------------------------------------------------------


def test_references_update_repairs_a_corrupt_image(tmp_path, monkeypatch, capsys):
    from phongref import references

    monkeypatch.setenv(references.ENV_DIR, str(tmp_path))
    references.update(["emissive"])
    image = references.image_path("emissive")
    image.write_bytes(b"garbage, not an EXR")
    (status,) = references.check(["emissive"])
    assert status.image == "corrupt" and not status.ok
    rc, out, err = run(["references", "emissive"], capsys)
    assert rc == 1 and "image corrupt" in out and not err
    rc, out, _ = run(["compare", "emissive"], capsys)
    assert rc == 2
    rc, out, _ = run(["references", "--update", "emissive"], capsys)
    assert rc == 0 and "rewrote: image corrupt" in out
    assert all(s.ok for s in references.check(["emissive"]))
    references.scene_path("emissive").write_bytes(b"\xff\xfe not utf-8")
    (status,) = references.check(["emissive"])
    assert status.scene == "corrupt"
    references.update(["emissive"])
    assert all(s.ok for s in references.check(["emissive"]))


def test_doctor_refuses_a_garbage_variant(monkeypatch, capsys):
    monkeypatch.setenv(mv.ENV_VARIANT, "garbage")
    mv.choose_variant.cache_clear()
    try:
        rc, out, err = run(["doctor"], capsys)
    finally:
        mv.choose_variant.cache_clear()
    assert rc == 2 and not out
    assert "PHONGREF_MITSUBA_VARIANT='garbage': must be one of" in one_error_line(err)


def test_closed_pipe_is_a_quiet_exit_0():
    proc = subprocess.Popen(CLI + ["list"], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    proc.stdout.close()  # as `| head -0`: nobody reads
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=120) == 0 and err == ""
    shell = subprocess.run(f"{sys.executable} -m phongref.cli list | head -1", shell=True,
                           capture_output=True, text=True, timeout=120)
    assert len(shell.stdout.splitlines()) == 1 and shell.stderr == ""


# --- 8: the user's umask --------------------------------------------------------------------


@pytest.mark.parametrize("umask, file_mode, dir_mode", [(0o022, 0o644, 0o755), (0o077, 0o600, 0o700)])
def test_files_follow_the_umask(umask, file_mode, dir_mode, tmp_path, capsys):
    old = os.umask(umask)
    try:
        out = tmp_path / "rep"
        assert run(["report", "-o", str(out), "emissive", "--no-gallery"], capsys)[0] == 0
        assert run(["render", "emissive", "-o", str(tmp_path / "e.png")], capsys)[0] == 0
    finally:
        os.umask(old)

    def mode(p):
        return stat.S_IMODE(p.stat().st_mode)

    (run_dir,) = out.glob("run-2*")
    assert mode(out / "index.html") == file_mode and mode(tmp_path / "e.png") == file_mode
    assert mode(out / publish.FOLDER_MARKER) == file_mode
    assert mode(run_dir) == dir_mode and mode(run_dir / "setups") == dir_mode
    assert {mode(p) for p in run_dir.rglob("*.png")} == {file_mode}


# --- messages name what the user gave (found by a hostile-user pass) -------------------------


@pytest.mark.parametrize("argv, words", [
    (["report", "-o", "{file}", "emissive", "--no-gallery"], ["afile: not a directory"]),
    (["render", "--all", "-o", "{file}"], ["afile: not a directory"]),
    (["render", "phong", "-o", "{file}/x.png"], ["afile: not a directory"]),
    (["compare", ""], ["an empty name"]),
    (["render", "", "-o", "x.png"], ["name a setup or a scene file"]),
    (["check", "/dev/null", "--against", "phong"], ["/dev/null: not a regular file"]),
])
def test_messages_name_what_the_user_gave(argv, words, tmp_path, capsys):
    afile = tmp_path / "afile"
    afile.write_text("mine")
    rc, _, err = run([a.replace("{file}", str(afile)) for a in argv], capsys)
    line = one_error_line(err)
    assert rc == 2 and all(w in line for w in words), line
    assert afile.read_text() == "mine"


def test_a_missing_reference_folder_is_named(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("PHONGREF_REFERENCE_DIR", str(tmp_path / "nowhere"))
    rc, _, err = run(["compare", "phong"], capsys)
    assert rc == 2 and "PHONGREF_REFERENCE_DIR" in one_error_line(err) and "no such folder" in err


def test_an_unknown_top_level_key_lists_every_known_one(tmp_path):
    path = tmp_path / "typo.toml"
    path.write_text('camra = 1\n')
    with pytest.raises(SceneError) as info:
        load_scene(path)
    assert info.value.key == "camra"
    assert "depth_cue" in str(info.value) and "camera" in str(info.value)


def test_ctrl_c_after_a_mitsuba_render_is_still_a_keyboard_interrupt():
    # mi.render leaves its own C-level SIGINT handler installed; a Ctrl-C during later numpy work
    # used to segfault the process (phongref problems, report).
    script = ("import os, signal, threading\n"
              "from phongref import setups\n"
              "from phongref.mitsuba.render import render_mitsuba\n"
              "from phongref.native import render\n"
              "s = setups.load('phong')\n"
              "render_mitsuba(s)\n"
              "threading.Timer(1.0, lambda: os.kill(os.getpid(), signal.SIGINT)).start()\n"
              "try:\n"
              "    while True:\n"
              "        render(s, threads=1)\n"
              "except KeyboardInterrupt:\n"
              "    print('interrupted cleanly')\n")
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0 and "interrupted cleanly" in proc.stdout, (proc.returncode, proc.stderr[-2000:])


# --- issue 18: accepted means correct, one clear message for every bad input ----------------------


def dim_mirror_showing_a_lamp(**render):
    """A mirror of kr = 1e-5 fills the view; behind the camera a lamp of ki = 10 fills its reflection."""
    return parse_scene({
        "render": {"width": 16, "height": 12, "integrator": "whitted", "max_depth": 2, **render},
        "camera": {"origin": [0.0, 0.0, 0.0], "target": [0.0, 0.0, -1.0], "up": [0.0, 1.0, 0.0], "fov": 20.0},
        "materials": {"mirror": {"kr": 1e-5}, "lamp": {"ki": 10.0}},
        "objects": [{"type": "rectangle", "material": "mirror",
                     "transform": [{"scale": 10.0}, {"translate": [0.0, 0.0, -5.0]}]},
                    {"type": "sphere", "center": [0.0, 0.0, 10.0], "radius": 5.0, "material": "lamp"}]})


def test_whitteds_default_traces_every_child_however_little_it_carries():
    # Every pixel is the lamp seen in the mirror: kr·ki = 1e-5·10 = 1e-4 (the mirror itself is black).
    # The old default min_weight = 1e-4 dropped that child: a black image, 1e-4 from the exact sum.
    from phongref.mitsuba import render_mitsuba
    from phongref.native import render

    exact = np.float32(1e-5) * np.float32(10.0)
    scene = dim_mirror_showing_a_lamp()
    assert scene.render.min_weight == 0.0
    for image in (render(scene), render_mitsuba(scene)):
        np.testing.assert_allclose(image, exact, rtol=1e-6)
    cut = dim_mirror_showing_a_lamp(min_weight=1e-4)  # the cut, asked for, drops it in both renderers
    assert render(cut).max() == 0.0 and render_mitsuba(cut).max() == 0.0


@pytest.mark.parametrize("argv, words", [
    (["bake", "bake_high#0", "bake_low#0", "-o", "n.png", "--cage", "-1"], "--cage: must be a finite distance > 0, got '-1'"),
    (["bake", "bake_high#0", "bake_low#0", "-o", "n.png", "--cage", "0"], "--cage: must be a finite distance > 0, got '0'"),
    (["bake", "bake_high#0", "bake_low#0", "-o", "n.png", "--max-distance", "-1"], "--max-distance: must be a finite distance >= 0"),
    (["bake", "bake_high", "bake_low", "-o", "n.png"], "bake_high: a setup, not a mesh file; name its mesh object: bake_high#0"),
    (["bake", "phong", "bake_low#0", "-o", "n.png"], "phong: a setup with no mesh object, not a mesh file"),
])
def test_bake_arguments_are_refused_by_their_own_rule(argv, words, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    rc, _, err = run(argv, capsys)
    assert rc == 2 and words in err and "Traceback" not in err, err
    assert len(err.strip().splitlines()) == 1 and not (tmp_path / "n.png").exists()


@pytest.mark.parametrize("name, text, words", [
    ("huge.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 99999999999999999999\n",
     "line 4: vertex index '99999999999999999999' is out of range"),
    ("middle.ply", "ply\nformat binary_middle_endian 1.0\nelement vertex 3\nend_header\n",
     "line 2: unknown PLY format 'binary_middle_endian'"),
    ("frac.ply", "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
                 "element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1.9 2\n",
     "line 13 (face 0): vertex_indices: '1.9' is not a whole number"),
])
def test_a_bad_mesh_file_is_one_line_and_exit_2(name, text, words, tmp_path, capsys):
    (tmp_path / name).write_text(text)
    scene = copy.deepcopy(BASE)
    scene["objects"] = [{"type": "mesh", "material": "m", "file": name}]
    path = write(tmp_path, scene)
    rc, _, err = run(["render", str(path), "-o", str(tmp_path / "out.png")], capsys)
    line = one_error_line(err)
    assert rc == 2 and f"{path}: objects[0].file: {tmp_path / name}: {words}" in line, line
    assert not (tmp_path / "out.png").exists()
