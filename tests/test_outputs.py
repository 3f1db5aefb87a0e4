"""Nothing a user owns is ever lost (issue 18): no command writes over a file it reads, a folder
phongref writes into loses only files phongref wrote, and every refusal comes before any rendering,
as one line (exit 2) that leaves every file as it was: bytes, mtimes and inodes."""

import copy
import json
import os
import stat
from pathlib import Path

import numpy as np
import pytest
import tomli_w
from PIL import Image
from test_validation import BASE

import phongref.compare.check
import phongref.mitsuba
import phongref.mitsuba.render
import phongref.native
import phongref.native.bake
import phongref.native.raytree
import phongref.report
from phongref import references, setups, terms_output
from phongref.cli import main
from phongref.errors import PhongrefError
from phongref.report import publish
from phongref.scene import load_scene

QUAD_OBJ = """v -1 -1 0
v 1 -1 0
v 1 1 0
v -1 1 0
vt 0 0
vt 1 0
vt 1 1
vt 0 1
f 1/1 2/2 3/3
f 1/1 3/3 4/4
"""
SMALL = ["--width", "16", "--height", "12"]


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


def snapshot(root: Path) -> dict:
    """Every entry under ``root``: what it is (bytes, link target), its mtime, inode and mode."""
    state = {}
    for p in sorted([root, *root.rglob("*")]):
        st = p.lstat()
        if p.is_symlink():
            what = ("link", os.readlink(p))
        elif p.is_dir():
            what = ("dir", None)
        else:
            what = ("file", p.read_bytes() if stat.S_ISREG(st.st_mode) else None)
        state[p.relative_to(root).as_posix()] = (what, st.st_mtime_ns, st.st_ino, stat.S_IMODE(st.st_mode))
    return state


def forbid_rendering(monkeypatch):
    """Make every renderer and every command's work raise: a refusal must come before any of it."""
    def rendered(*args, **kwargs):
        raise AssertionError("rendered before refusing")

    for module, name in [(phongref.native, "render"), (phongref.native, "render_terms"),
                         (phongref.mitsuba, "render_mitsuba"), (phongref.mitsuba.render, "render_mitsuba_terms"),
                         (phongref.native.raytree, "ray_tree"), (phongref.native.bake, "bake_normal_map"),
                         (phongref.compare.check, "check_image"), (phongref.report, "build_report"),
                         (references, "_fresh")]:
        monkeypatch.setattr(module, name, rendered)


@pytest.fixture
def no_render(monkeypatch):
    forbid_rendering(monkeypatch)


def _png(path: Path, rgb) -> None:
    Image.fromarray(np.full((4, 4, 3), rgb, np.uint8), "RGB").save(path)


@pytest.fixture
def scene_dir(tmp_path):
    """A scene that reads a mesh, a bitmap texture, a bump height map and a normal map."""
    (tmp_path / "mesh.obj").write_text(QUAD_OBJ)
    _png(tmp_path / "tex.png", (200, 120, 40))
    _png(tmp_path / "height.png", (90, 90, 90))
    _png(tmp_path / "normal.png", (128, 128, 255))
    data = copy.deepcopy(BASE)
    data["materials"] = {
        "wood": {"kd": 0.5, "Od": {"bitmap": "tex.png"}, "bump": {"bitmap": "height.png", "scale": 0.01}},
        "mapped": {"kd": 0.5, "normal_map": "normal.png"},
    }
    data["objects"] = [{"type": "sphere", "center": [0.0, 0.0, 0.0], "radius": 1.0, "material": "mapped"},
                       {"type": "mesh", "file": "mesh.obj", "material": "wood"}]
    text = tomli_w.dumps(data)
    for name in ("scene.toml", "scene.png", "scene.exr", "scene.svg", "scene.pov"):
        (tmp_path / name).write_text(text)
    return tmp_path


def test_a_scene_lists_every_file_it_reads(scene_dir, monkeypatch):
    monkeypatch.chdir(scene_dir)
    files = load_scene("scene.toml").input_files()
    real = {os.path.realpath(p): what for p, what in files.items()}
    expected = {"scene.toml": "the scene file", "tex.png": "the bitmap of materials.wood.Od",
                "height.png": "the bitmap of materials.wood.bump",
                "normal.png": "the bitmap of materials.mapped.normal_map",
                "mesh.obj": "the mesh file of objects[1]"}
    assert real == {str(scene_dir / name): what for name, what in expected.items()}
    # A generated mesh and procedural maps read no file; a built-in setup reads its own TOML.
    assert list(setups.load("bump_sine").input_files().values()) == ["the scene file"]


def _hard(scene_dir, name, target):
    os.link(scene_dir / target, scene_dir / name)
    return name


def _sym(scene_dir, name, target):
    os.symlink(target, scene_dir / name)
    return name


# argv (run in the scene's folder), a setup step, and the input the message must name.
INPUT_CASES = [
    (["render", "scene.png", "-o", "scene.png"], None, "scene.png"),
    (["render", "scene.png", "-o", "scene.png", "--renderer", "mitsuba"], None, "scene.png"),
    (["render", "scene.exr", "-o", "scene.exr"], None, "scene.exr"),
    (["render", "scene.toml", "-o", "tex.png"], None, "tex.png"),
    (["render", "scene.toml", "-o", "height.png"], None, "height.png"),
    (["render", "scene.toml", "-o", "normal.png", "--renderer", "raster"], None, "normal.png"),
    (["render", "scene.toml", "-o", "./sub/../tex.png"], "mkdir sub", "tex.png"),
    (["render", "scene.toml", "-o", "hard.png"], ("hard", "hard.png", "mesh.obj"), "mesh.obj"),
    (["render", "scene.exr", "-o", "link.exr"], ("sym", "link.exr", "scene.exr"), "scene.exr"),
    (["render", "scene.toml", "-o", "texlink.png", "--renderer", "mitsuba"], ("sym", "texlink.png", "tex.png"),
     "tex.png"),
    (["raytree", "scene.svg", "--pixel", "3", "3", "-o", "scene.svg"], None, "scene.svg"),
    (["bake", "scene.png#1", "scene.png#1", "-o", "scene.png", "--size", "8"], None, "scene.png"),
    (["bake", "mesh.obj", "mesh.obj", "-o", "m.exr", "--size", "8"], ("hard", "m.exr", "mesh.obj"), "mesh.obj"),
    (["bake", "scene.toml#1", "mesh.obj", "-o", "tex.png", "--size", "8"], None, "tex.png"),
    (["export", "scene.pov", "--povray", "-o", "scene.pov"], None, "scene.pov"),
    (["export", "scene.toml", "--povray", "-o", "s.pov"], ("hard", "s.pov", "scene.toml"), "scene.toml"),
]


@pytest.mark.parametrize("argv, setup, named", INPUT_CASES)
def test_an_output_that_is_an_input_is_refused_before_rendering(argv, setup, named, scene_dir, monkeypatch,
                                                                 capsys, no_render):
    monkeypatch.chdir(scene_dir)
    if setup == "mkdir sub":
        (scene_dir / "sub").mkdir()
    elif setup is not None:
        {"hard": _hard, "sym": _sym}[setup[0]](scene_dir, *setup[1:])
    before = snapshot(scene_dir)
    rc, _, err = run(argv, capsys)
    line = one_error_line(err)
    assert rc == 2 and line.startswith("phongref: error: -o ") and named in line, line
    assert "an input of this command" in line
    assert snapshot(scene_dir) == before


@pytest.mark.parametrize("argv", [
    ["render", "phong", "-o", "name.png/"],
    ["render", "phong", "-o", "name.exr/."],
    ["bake", "bake_high#0", "bake_low#0", "-o", "n.png/"],
    ["raytree", "whitted_refraction", "--pixel", "4", "4", "-o", "tree.svg/"],
    ["export", "phong", "--povray", "-o", "p.pov/"],
])
def test_a_trailing_slash_names_a_folder_not_a_file(argv, tmp_path, monkeypatch, capsys, no_render):
    monkeypatch.chdir(tmp_path)
    rc, _, err = run(argv, capsys)
    assert rc == 2 and "a trailing slash names a folder" in one_error_line(err)
    assert list(tmp_path.iterdir()) == []


def test_a_directory_or_a_fifo_is_not_replaced_by_an_image(tmp_path, monkeypatch, capsys, no_render):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "d.png").mkdir()
    (tmp_path / "d.png" / "mine.txt").write_text("mine")
    os.mkfifo(tmp_path / "f.png")
    os.symlink("nowhere.png", tmp_path / "dangling.png")
    (tmp_path / "notes.txt").write_text("mine")
    os.symlink("notes.txt", tmp_path / "notes.png")
    before = snapshot(tmp_path)
    for out, words in [("d.png", "is a directory"), ("f.png", "not a regular file"),
                       ("dangling.png", "which does not exist"), ("notes.png", "a file of another type")]:
        rc, _, err = run(["render", "phong", "-o", out], capsys)
        assert rc == 2 and words in one_error_line(err)
    assert snapshot(tmp_path) == before


def test_a_symlinked_output_is_written_through(tmp_path, capsys):
    target = tmp_path / "real.png"
    target.write_bytes(b"old")
    (tmp_path / "link.png").symlink_to("real.png")
    assert run(["render", "phong", "-o", str(tmp_path / "link.png"), *SMALL], capsys)[0] == 0
    assert os.readlink(tmp_path / "link.png") == "real.png"  # still the link
    assert target.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["link.png", "real.png"]


def test_render_all_into_a_file_is_refused_before_rendering(tmp_path, capsys, no_render):
    (tmp_path / "afile").write_text("mine")
    before = snapshot(tmp_path)
    rc, _, err = run(["render", "--all", "-o", str(tmp_path / "afile" / "sub")], capsys)
    assert rc == 2 and "afile: not a directory" in one_error_line(err)
    assert snapshot(tmp_path) == before


# --- render --terms -o DIR --------------------------------------------------------------------


def _terms(out, capsys, scene="phong"):
    return run(["render", scene, "--terms", "-o", str(out), *SMALL], capsys)


def _marker(folder: Path) -> dict:
    return json.loads((folder / terms_output.MARKER).read_text())


def test_an_unmarked_folder_holding_a_terms_json_is_refused(tmp_path, capsys, no_render):
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("keep me")
    (mine / "terms.json").write_text('{"mine": true}')
    before = snapshot(tmp_path)
    rc, _, err = _terms(mine, capsys)
    assert rc == 2 and "phongref did not write" in one_error_line(err)
    assert snapshot(tmp_path) == before


def test_a_users_files_in_a_terms_folder_stay_and_stale_terms_go(tmp_path, capsys):
    out = tmp_path / "t"
    assert _terms(out, capsys, "shadows")[0] == 0  # two lights
    (out / "notes.txt").write_text("keep me")
    (out / "sub").mkdir()
    (out / "sub" / "render.png").write_text("mine too")
    assert _terms(out, capsys, "phong")[0] == 0  # one light: diffuse_1, specular_1 go
    names = {p.name for p in out.iterdir()}
    written = set(terms_output.file_names(["emission", "ambient", "diffuse_0", "specular_0", "background"]))
    assert names == written | {terms_output.MARKER, "notes.txt", "sub"}
    assert (out / "notes.txt").read_text() == "keep me" and (out / "sub" / "render.png").read_text() == "mine too"
    marker = _marker(out)
    assert set(marker) == {"phongref", "files"} and set(marker["files"]) == written
    for name, record in marker["files"].items():  # the marker's digests are the files' own
        import hashlib

        data = (out / name).read_bytes()
        assert record == {"size": len(data), "sha256": hashlib.sha256(data).hexdigest()}
    assert [p.name for p in tmp_path.iterdir()] == ["t"]  # nothing left beside it
    assert not [p for p in out.iterdir() if p.name.startswith(terms_output.STAGING_PREFIX)]


def test_a_terms_folder_never_replaces_a_file_it_did_not_write(tmp_path, capsys, monkeypatch):
    out = tmp_path / "t"
    assert _terms(out, capsys, "phong")[0] == 0
    forbid_rendering(monkeypatch)
    (out / "diffuse_1.exr").write_bytes(b"the user's")  # where the next scene's term would go
    before = snapshot(tmp_path)
    rc, _, err = _terms(out, capsys, "shadows")
    line = one_error_line(err)
    assert rc == 2 and "diffuse_1.exr: not written by phongref" in line
    assert snapshot(tmp_path) == before
    (out / "diffuse_1.exr").unlink()
    with open(out / "render.png", "ab") as f:  # a file phongref wrote, changed by the user
        f.write(b"annotated")
    before = snapshot(tmp_path)
    rc, _, err = _terms(out, capsys, "shadows")
    assert rc == 2 and "render.png: changed since phongref wrote it" in one_error_line(err)
    assert snapshot(tmp_path) == before


def test_a_symlinked_terms_folder_is_written_through(tmp_path, capsys):
    (tmp_path / "real").mkdir()
    (tmp_path / "link").symlink_to("real")
    assert _terms(tmp_path / "link", capsys, "shadows")[0] == 0
    assert _terms(tmp_path / "link", capsys, "phong")[0] == 0
    assert (tmp_path / "link").is_symlink() and os.readlink(tmp_path / "link") == "real"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["link", "real"]  # no .link.old-XXXX
    assert json.loads((tmp_path / "real" / "terms.json").read_text())["scene"] == "phong"
    assert not (tmp_path / "real" / "diffuse_1.exr").exists()
    (tmp_path / "dangling").symlink_to("missing")
    rc, _, err = _terms(tmp_path / "dangling", capsys)
    assert rc == 2 and "which does not exist" in one_error_line(err)
    assert not (tmp_path / "missing").exists()


def test_a_terms_folder_holding_the_scenes_texture_is_refused(scene_dir, tmp_path, capsys):
    out = scene_dir / "t"
    assert _terms(out, capsys, "phong")[0] == 0
    data = tomli_w.dumps({**BASE, "materials": {"m": {"kd": 0.5, "Od": {"bitmap": "t/render.png"}}}})
    (scene_dir / "reuse.toml").write_text(data)
    before = snapshot(scene_dir)
    rc, _, err = _terms(out, capsys, str(scene_dir / "reuse.toml"))
    line = one_error_line(err)
    assert rc == 2 and "render.png" in line and "the bitmap of materials.m.Od" in line
    assert snapshot(scene_dir) == before


def test_a_swap_cut_short_leaves_files_the_next_run_knows(tmp_path, capsys, monkeypatch):
    out = tmp_path / "t"
    assert _terms(out, capsys, "shadows")[0] == 0
    real_replace = os.replace
    moved = []

    def cut_short(src, dst):
        if Path(src).parent.name.startswith(terms_output.STAGING_PREFIX) and Path(dst).parent == out:
            if len(moved) == 3:
                raise OSError(28, "No space left on device", str(dst))
            moved.append(dst)
        return real_replace(src, dst)

    monkeypatch.setattr(os, "replace", cut_short)
    rc, _, err = _terms(out, capsys, "phong")
    assert rc == 2 and "No space left" in one_error_line(err)
    monkeypatch.setattr(os, "replace", real_replace)
    assert "replacing" in _marker(out)  # both runs' files are listed while the swap is under way
    assert _terms(out, capsys, "phong")[0] == 0
    names = {p.name for p in out.iterdir()}
    assert names == set(_marker(out)["files"]) | {terms_output.MARKER}  # no stale term, nothing unknown


# --- folders: report, check --report, sweep, references --update ------------------------------


def _published_page(folder: Path, kind: str) -> Path:
    """A folder as an earlier ``kind`` page left it: marker, page, and a published run folder."""
    run_dir = folder / "run-20240101T000000-abc"
    run_dir.mkdir(parents=True)
    (folder / publish.FOLDER_MARKER).write_text(json.dumps({"phongref": kind, "page": "index.html",
                                                            "current": run_dir.name}))
    (folder / "index.html").write_text("<p>an earlier page</p>")
    (run_dir / publish.RUN_MARKER).write_text(json.dumps({"phongref": "run", "state": "published"}))
    return run_dir


def test_check_report_into_a_folder_holding_the_image_is_refused(tmp_path, capsys, no_render):
    run_dir = _published_page(tmp_path / "page", "check")
    _png(run_dir / "mine.png", (10, 20, 30))
    before = snapshot(tmp_path)
    rc, _, err = run(["check", str(run_dir / "mine.png"), "--against", "phong", "--report",
                      str(tmp_path / "page")], capsys)
    line = one_error_line(err)
    assert rc == 2 and line.startswith("phongref: error: --report ") and "the image to check" in line
    assert snapshot(tmp_path) == before


def test_check_report_refuses_a_foreign_page_before_checking(tmp_path, capsys, no_render):
    (tmp_path / "page").mkdir()
    (tmp_path / "page" / "index.html").write_text("<p>mine</p>")
    _png(tmp_path / "img.png", (10, 20, 30))
    before = snapshot(tmp_path)
    rc, _, err = run(["check", str(tmp_path / "img.png"), "--against", "phong", "--report",
                      str(tmp_path / "page")], capsys)
    assert rc == 2 and "not written by phongref" in one_error_line(err)
    assert snapshot(tmp_path) == before


def test_a_report_into_a_folder_holding_its_scene_is_refused(tmp_path, capsys, no_render):
    run_dir = _published_page(tmp_path / "reports", "report")
    (run_dir / "mine.toml").write_text(tomli_w.dumps(BASE))
    before = snapshot(tmp_path)
    rc, _, err = run(["report", "-o", str(tmp_path / "reports"), str(run_dir / "mine.toml"), "--no-gallery"],
                     capsys)
    line = one_error_line(err)
    assert rc == 2 and "the scene file" in line and "would replace or delete" in line
    assert snapshot(tmp_path) == before


@pytest.mark.slow
def test_a_report_beside_its_scene_leaves_the_scene(tmp_path, capsys):
    scene = tmp_path / "mine.toml"
    scene.write_text(tomli_w.dumps(BASE))
    (tmp_path / "notes.txt").write_text("keep me")
    before = {p.name: snapshot(p) for p in (scene, tmp_path / "notes.txt")}
    assert run(["report", "-o", str(tmp_path), str(scene), "--no-gallery"], capsys)[0] == 0
    assert (tmp_path / "index.html").is_file()
    assert {p.name: snapshot(p) for p in (scene, tmp_path / "notes.txt")} == before


@pytest.mark.parametrize("name, text, scene", [
    ("sweep.json", '{"mine": 1}', "s.toml"),
    ("heatmap.png", "mine", "s.toml"),
    ("sweep.json", tomli_w.dumps(BASE), "sw/sweep.json"),  # the scene file itself
])
def test_a_sweep_never_replaces_a_users_summary_or_heat_map(name, text, scene, tmp_path, capsys, no_render):
    out = tmp_path / "sw"
    out.mkdir()
    (out / name).write_text(text)
    scene = tmp_path / scene
    if not scene.exists():
        scene.write_text(tomli_w.dumps(BASE))
    before = snapshot(tmp_path)
    rc, _, err = run(["sweep", str(scene), "--param", "materials.m.kd=0.2,0.4", "-o", str(out),
                      "--workers", "0"], capsys)
    assert rc == 2 and "not written by phongref sweep" in one_error_line(err)
    assert snapshot(tmp_path) == before


def test_sweep_refuses_to_write_its_page_over_an_input(tmp_path, capsys):
    from phongref.sweep import plan_sweep
    from phongref.sweep.page import HEATMAP

    out = tmp_path / "sw"
    out.mkdir()
    (out / "sweep.json").write_text(json.dumps({"phongref": "sweep"}))  # an earlier sweep's folder
    data = {**BASE, "materials": {"m": {"kd": 0.5, "Od": {"bitmap": f"sw/{HEATMAP}"}}}}
    _png(out / HEATMAP, (1, 2, 3))
    (tmp_path / "s.toml").write_text(tomli_w.dumps(data))
    before = snapshot(tmp_path)
    with pytest.raises(PhongrefError, match=r"the bitmap of materials.m.Od \(.*\), an input of this command"):
        plan_sweep(str(tmp_path / "s.toml"), ["materials.m.kd=0.2,0.4"], out)
    assert snapshot(tmp_path) == before


def test_references_update_never_writes_into_an_installed_package(tmp_path, monkeypatch, capsys, no_render):
    packaged = tmp_path / "site-packages" / "phongref" / "_reference"
    (packaged / "images").mkdir(parents=True)
    monkeypatch.delenv(references.ENV_DIR, raising=False)
    monkeypatch.setattr(references, "PACKAGED_DIR", packaged)
    assert references.reference_dir() == packaged
    before = snapshot(tmp_path)
    rc, _, err = run(["references", "--update", "phong"], capsys)
    line = one_error_line(err)
    assert rc == 2 and f"set {references.ENV_DIR}=DIR" in line and str(packaged) in line
    assert snapshot(tmp_path) == before
    monkeypatch.setenv(references.ENV_DIR, str(tmp_path / "mine"))
    assert references.update_root() == tmp_path / "mine"


def test_an_editable_install_reads_and_updates_the_checkouts_references(monkeypatch):
    monkeypatch.delenv(references.ENV_DIR, raising=False)
    checkout = Path(__file__).resolve().parents[1] / "reference"
    assert references.reference_dir() == checkout == references.update_root()
    assert (checkout / "images" / "phong.exr").is_file()


@pytest.mark.slow
def test_references_update_writes_to_the_folder_the_variable_names(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv(references.ENV_DIR, str(tmp_path / "refs"))
    rc, out, _ = run(["references", "--update", "phong"], capsys)
    assert rc == 0 and f"rewritten under {tmp_path / 'refs'}/" in out
    assert sorted(p.relative_to(tmp_path).as_posix() for p in tmp_path.rglob("*.*")) == [
        "refs/images/phong.exr", "refs/scenes/phong.xml"]
    assert run(["references", "phong"], capsys)[0] == 0
    assert run(["compare", "phong"], capsys)[0] == 0
