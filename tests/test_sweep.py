"""phongref sweep: --param parsing, the grid on Dask (local and an outside cluster), resuming, failures.

The images are checked against a closed form computed here: a sphere of radius 1
lit by a directional light travelling along the view axis shows
``kd·Ip·N·L`` with N·L the z of the hit point, found by intersecting each
pixel's centre ray with the sphere.
"""

import json
import math
import os
import platform
import socket
import subprocess
import sys
import time
import warnings
from pathlib import Path

import numpy as np
import pytest

from phongref.cli import main
from phongref.errors import PhongrefError, SceneWarning
from phongref.image import read_exr
from phongref.scene import parse_scene, tomllib
from phongref.sweep import ParamError, parse_param, plan_sweep, run_sweep
from phongref.sweep.grid import build_grid

W, H, FOV, EYE = 32, 24, 30.0, 5.0

SCENE = f"""\
description = "a diffuse sphere lit along the view axis"

[render]
width = {W}
height = {H}
spp = 1

[camera]
origin = [0.0, 0.0, {EYE}]
target = [0.0, 0.0, 0.0]
up = [0.0, 1.0, 0.0]
fov = {FOV}

[[lights]]
type = "directional"
direction = [0.0, 0.0, -1.0]
intensity = [1.0, 1.0, 1.0]

[materials.m]
kd = 0.5

[[objects]]
type = "sphere"
center = [0.0, 0.0, 0.0]
radius = 1.0
material = "m"
"""

KD = "materials.m.kd=0.25,0.75"
IP = "lights[0].intensity=0.5,1"


def closed_form(kd: float, ip: float) -> tuple[np.ndarray, np.ndarray]:
    """``kd·Ip·N·L`` at each pixel centre (0 where the ray misses), and where a pixel is far from the outline.

    The pixel centre (j + ½)/W, (i + ½)/H maps to the direction (±tan(fov/2)(1 − 2u),
    ±tan(fov/2)·H/W·(1 − 2v), −1); the signs do not matter, as the scene is
    symmetric about the view axis. With the eye at (0, 0, 5): t² + 2t(o·d) + 24 = 0.
    """
    tan_half = math.tan(math.radians(FOV) / 2)
    u = (np.arange(W) + 0.5) / W
    v = (np.arange(H) + 0.5) / H
    a = tan_half * (1 - 2 * u)[None, :]
    b = tan_half * H / W * (1 - 2 * v)[:, None]
    norm = np.sqrt(a * a + b * b + 1)
    dz = -1 / norm
    od = EYE * dz
    disc = od * od - (EYE * EYE - 1)
    hit = disc > 0
    t = -od - np.sqrt(np.where(hit, disc, 0))
    nz = np.where(hit, EYE + t * dz, 0.0)
    return kd * ip * nz, np.abs(disc) > 1e-3


def page_links_exist(folder: Path) -> None:
    import re

    page = (folder / "index.html").read_text()
    links = re.findall(r'(?:src|data-a|data-b)="([^"#]+)"', page)
    assert links
    for link in links:
        assert (folder / link).is_file(), link


@pytest.fixture(scope="module")
def scene_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("scene") / "lit.toml"
    path.write_text(SCENE)
    return path


@pytest.fixture(scope="module")
def swept(scene_file, tmp_path_factory):
    """The 2 × 2 sweep of kd and Ip, rendered once on a local cluster of two worker processes."""
    out = tmp_path_factory.mktemp("sweep") / "kd-ip"
    plan = plan_sweep(str(scene_file), [KD, IP], out)
    result = run_sweep(plan, workers=2)
    return plan, result


def cell_image(out: Path, record: dict, role: str = "native") -> np.ndarray:
    return read_exr(out / "cells" / record["key"] / record["exr"][role])


# --------------------------------------------------------------------------
# Keys and values


def test_ranges_are_inclusive_and_as_typed():
    p = parse_param("materials.m.kd=0.1:1.0:10")
    assert p.key == "materials.m.kd" and p.path == ("materials", "m", "kd")
    assert p.values == (0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0)  # not 0.30000000000000004
    assert parse_param("materials.m.n=3,5,10,27,200").values == (3, 5, 10, 27, 200)
    assert parse_param("x=-1:1:3").values == (-1.0, 0.0, 1.0)


def test_keys_with_indices_and_quotes():
    assert parse_param("lights[0].intensity[2]=1").path == ("lights", 0, "intensity", 2)
    p = parse_param('materials."my.mat".Od[1]=0,1')
    assert p.path == ("materials", "my.mat", "Od", 1) and p.key == 'materials."my.mat".Od[1]'


@pytest.mark.parametrize("spec, words", [
    ("materials.m.kd", "expected KEY=VALUES"),
    ("=1,2", "no key before '='"),
    ("materials..kd=1", "malformed key"),
    ("materials.m.kd[=1", "malformed key"),
    ("materials.m.kd=0:1", "START:STOP:COUNT"),
    ("materials.m.kd=0:1:1", "count of a range must be an integer in 2..1000"),
    ("materials.m.kd=0:1:2.5", "count of a range"),
    ("materials.m.kd=a,b", "'a' is not a number"),
    ("materials.m.kd=1,,2", "an empty value"),
    ("materials.m.kd=nan", "not a finite number"),
    ("materials.m.kd=0.5,0.5", "appears twice"),
    ("materials.m.kd=1_0", "value '1_0' is not a number"),  # float() reads it as 10
    ("materials.m.kd=0:1_0:3", "stop '1_0' is not a number"),
])
def test_malformed_params_name_the_param(spec, words):
    with pytest.raises(ParamError) as info:
        parse_param(spec)
    assert str(info.value).startswith(f"--param {spec}: ") and words in str(info.value)


@pytest.mark.parametrize("spec, words", [
    ("materials.q.kd=1", "materials.q is not in the scene (materials holds m)"),
    ("materials.m.kdd=1", "materials.m.kdd: unknown key"),
    ("lights[0].type=1", "lights[0].type is a string ('directional'), not a number"),
    ("lights[2].intensity=1", "lights has 1 entry (indices 0..0), no [2]"),
    ("lights.intensity=1", "index it with [i]"),
    ("render.width=32:100:4", "render.width holds an integer; the value 54.6666666667 is not a whole number"),
    ("materials.m.kd=-0.5,0.5", "the value -0.5 is rejected: materials.m.kd: must be >= 0, got -0.5"),
    ("render.spp=1,2", "the value 2 is rejected: render.spp: must be a perfect square"),
    ("materials.m.ks[0]=0,1", "materials.m.ks is not in the scene (materials.m holds kd); it is a number "
                              "(default 0), not an array: sweep materials.m.ks=..."),
    ("lights[0].attenuation[1]=0,1", "lights[0].attenuation is not in the scene (lights[0] holds direction, "
                                     "intensity, type)"),  # a directional light has none
    ("lights.0.intensity=1", "lights is an array: index it with [i], not .0 (write lights[0].intensity)"),
    ("lights.intensity[1]=1", "index it with [i] before .intensity (e.g. lights[0].intensity[1])"),
])
def test_params_are_checked_against_every_cell_before_any_work(scene_file, tmp_path, spec, words):
    out = tmp_path / "never"
    with pytest.raises(ParamError) as info:
        plan_sweep(str(scene_file), [spec, "camera.fov=20,30"], out)
    assert str(info.value).startswith(f"--param {spec}: ") and words in str(info.value), str(info.value)
    assert not out.exists()


def test_a_key_swept_twice_or_inside_another_is_refused(scene_file, tmp_path):
    with pytest.raises(ParamError, match="already swept"):
        plan_sweep(str(scene_file), ["materials.m.kd=0,1", "materials.m.kd=0.5,1"], tmp_path / "o")
    with pytest.raises(ParamError, match=r"lights\[0\].intensity\[1\] lies inside lights\[0\].intensity"):
        plan_sweep(str(scene_file), ["lights[0].intensity=0,1", "lights[0].intensity[1]=0,1"], tmp_path / "o")


def test_colours_by_component_or_whole(scene_file):
    data = tomllib.loads(scene_file.read_text())
    params, cells = build_grid(data, [parse_param("lights[0].intensity[1]=0.2,0.4"),
                                      parse_param("materials.m.Od=0.5,1")])
    scenes = [parse_scene(c.data, str(scene_file)) for c in cells]
    assert [s.lights[0].intensity for s in scenes[:2]] == [(1.0, 0.2, 1.0), (1.0, 0.4, 1.0)]
    assert [s.materials["m"].Od for s in scenes[::2]] == [(0.5, 0.5, 0.5), (1.0, 1.0, 1.0)]
    # The first parameter varies fastest: columns within a row.
    assert [c.index for c in cells] == [(0, 0), (1, 0), (0, 1), (1, 1)]
    # The base data is left as it was.
    assert data["lights"][0]["intensity"] == [1.0, 1.0, 1.0] and "Od" not in data["materials"]["m"]


def test_components_of_a_colour_left_at_its_default(scene_file, tmp_path):
    """Od[0] with no Od, and a point light's attenuation[1] with no attenuation, start from the parser's
    defaults: (1, 1, 1) and "none", which is (1, 0, 0)."""
    params, cells = build_grid(tomllib.loads(scene_file.read_text()),
                               [parse_param("materials.m.Od[0]=0.1,0.5"), parse_param("materials.m.Os[2]=0,1")])
    scenes = [parse_scene(c.data, str(scene_file)) for c in cells]
    assert [s.materials["m"].Od for s in scenes[:2]] == [(0.1, 1.0, 1.0), (0.5, 1.0, 1.0)]
    assert [s.materials["m"].Os for s in scenes[::2]] == [(1.0, 1.0, 0.0), (1.0, 1.0, 1.0)]
    point = tomllib.loads(scene_file.read_text().replace('type = "directional"\ndirection = [0.0, 0.0, -1.0]',
                                                          'type = "point"\nposition = [0.0, 0.0, 5.0]'))
    for spec, expected in [("lights[0].attenuation[1]=0.1,0.5", [(1.0, 0.1, 0.0), (1.0, 0.5, 0.0)]),
                           ("lights[0].attenuation=0.5,1", [(0.5,) * 3, (1.0,) * 3])]:
        _, cells = build_grid(point, [parse_param(spec)])
        assert [parse_scene(c.data).lights[0].attenuation.c for c in cells] == expected, spec
    assert "attenuation" not in point["lights"][0]
    # The same through phongref sweep, checked and hashed like any key.
    plan = plan_sweep(str(scene_file), ["materials.m.Od[0]=0.1,0.5", KD], tmp_path / "o")
    assert len({t.key for t in plan.tasks}) == 4
    with pytest.raises(ParamError, match=r"materials.m.Od has 3 components \(indices 0..2\), no \[3\]"):
        plan_sweep(str(scene_file), ["materials.m.Od[3]=0,1"], tmp_path / "o")


def test_cli_usage_errors_exit_2_with_one_line(scene_file, tmp_path, capsys):
    for argv, words in [
        (["--param", "materials.m.ks=-1,1"], "--param materials.m.ks=-1,1: the value -1 is rejected"),
        (["--param", KD, "--metric", "ssim"], "--metric ssim: not measured with --renderer native"),
        (["--param", KD, "--workers", "-1"], "--workers: must be 0 (this process) or more"),
        (["--param", KD, "--workers", "2", "--scheduler", "tcp://127.0.0.1:9"], "--workers: sizes the local"),
        (["--param", "render.width=2,8", "--renderer", "both"], "a comparison needs at least 3x3 pixels"),
    ]:
        rc = main(["sweep", str(scene_file), *argv, "-o", str(tmp_path / "o")])
        err = capsys.readouterr().err.strip()
        assert rc == 2 and len(err.splitlines()) == 1 and words in err, err
    assert not (tmp_path / "o").exists()


# --------------------------------------------------------------------------
# The grid on a local cluster


def test_cells_match_the_closed_form_and_a_direct_render(swept, scene_file):
    from phongref.native import render

    plan, result = swept
    assert result.rendered == 4 and result.skipped == 0 and not result.failed
    assert "2 worker processes" in result.where
    pids = {r["pid"] for r in result.records}
    assert os.getpid() not in pids and len(pids) <= 2  # rendered in the workers, not here
    data = tomllib.loads(scene_file.read_text())
    for record in result.records:
        (_, kd), (_, ip) = record["params"]
        image = cell_image(plan.out, record)
        assert image.shape == (H, W, 3)
        expected, clear = closed_form(kd, ip)
        np.testing.assert_allclose(image[clear], np.repeat(expected[clear, None], 3, axis=1), atol=2e-6)
        # The same scene, edited by hand, rendered in this process.
        data["materials"]["m"]["kd"] = kd
        data["lights"][0]["intensity"] = [ip] * 3
        assert np.array_equal(image, render(parse_scene(data, str(scene_file))))
    # The centre pixel grows linearly with kd (at each Ip), from 0.
    by = {tuple(v for _, v in r["params"]): cell_image(plan.out, r)[H // 2, W // 2, 1] for r in result.records}
    for ip in (0.5, 1):
        assert by[0.75, ip] / by[0.25, ip] == pytest.approx(3.0, rel=1e-6)
        assert by[0.25, ip] == pytest.approx(closed_form(0.25, ip)[0][H // 2, W // 2], rel=1e-6)


def test_the_page_shows_the_grid_and_a_heat_map(swept):
    plan, result = swept
    page = (plan.out / "index.html").read_text()
    for words in ("materials.m.kd", "lights[0].intensity", "0.25", "0.75", "mean_luminance", "heatmap.png"):
        assert words in page
    page_links_exist(plan.out)
    summary = json.loads((plan.out / "sweep.json").read_text())
    assert summary["params"] == [{"key": "materials.m.kd", "values": [0.25, 0.75]},
                                 {"key": "lights[0].intensity", "values": [0.5, 1.0]}]
    # The mean luminance (Rec. 709 of grey = the grey value) of each cell, from its own image.
    for cell in summary["cells"]:
        image = read_exr(plan.out / "cells" / cell["key"] / "native.exr")
        assert cell["metrics"]["mean_luminance"] == pytest.approx(float(image[..., 1].mean()), rel=1e-6)


def test_a_rerun_renders_nothing_and_a_deleted_cell_only_it(swept):
    plan, result = swept
    cells = plan.out / "cells"
    stamps = {r["key"]: (cells / r["key"] / "cell.json").stat().st_mtime_ns for r in result.records}
    again = run_sweep(plan_sweep(plan.source, [KD, IP], plan.out), workers=2)
    assert (again.rendered, again.skipped) == (0, 4) and again.where == "nothing to render"
    assert {k: (cells / k / "cell.json").stat().st_mtime_ns for k in stamps} == stamps
    gone = result.records[2]["key"]
    before = read_exr(cells / gone / "native.exr")
    import shutil

    shutil.rmtree(cells / gone)
    third = run_sweep(plan_sweep(plan.source, [KD, IP], plan.out), workers=2)
    assert (third.rendered, third.skipped) == (1, 3) and "1 worker process" in third.where
    assert np.array_equal(read_exr(cells / gone / "native.exr"), before)
    assert {k: (cells / k / "cell.json").stat().st_mtime_ns for k in stamps if k != gone} == {
        k: v for k, v in stamps.items() if k != gone}


def test_a_failing_cell_is_reported_with_its_parameters(scene_file, tmp_path, capsys):
    """A cell that cannot be put in place (its folder is taken by a file) fails; the others finish."""
    out = tmp_path / "sweep"
    plan = plan_sweep(str(scene_file), [KD, IP], out)
    blocked = next(t for t in plan.tasks if t.label == "materials.m.kd=0.75, lights[0].intensity=1")
    (out / "cells").mkdir(parents=True)
    (out / "cells" / blocked.key).write_text("not a cell")
    rc = main(["sweep", str(scene_file), "--param", KD, "--param", IP, "-o", str(out), "--workers", "2"])
    captured = capsys.readouterr()
    assert rc == 1
    assert "4 cells: 3 rendered by a local cluster of 2 worker processes" in captured.out
    assert "1 failed, 0 already in" in captured.out and "(1 cell failed)" in captured.out
    line = "cell materials.m.kd=0.75, lights[0].intensity=1: "
    assert line + f"{out / 'cells' / blocked.key}: exists and is not a complete sweep cell" in captured.err
    others = [t for t in plan.tasks if t is not blocked]
    for t in others:
        assert (out / "cells" / t.key / "native.exr").is_file()
    page = (out / "index.html").read_text()
    assert "materials.m.kd=0.75, lights[0].intensity=1" in page and "not a complete sweep cell" in page
    page_links_exist(out)
    # Once the obstacle is gone, a rerun renders that cell alone.
    (out / "cells" / blocked.key).unlink()
    assert main(["sweep", str(scene_file), "--param", KD, "--param", IP, "-o", str(out), "--workers", "2"]) == 0
    assert "4 cells: 1 rendered by a local cluster of 1 worker process in" in capsys.readouterr().out


def test_an_exception_in_a_render_fails_that_cell_only(scene_file, tmp_path, monkeypatch):
    import phongref.native as native

    real = native.render

    def render(scene, **kw):
        if scene.materials["m"].kd == 0.75 and scene.lights[0].intensity[0] == 0.5:
            raise ValueError("a renderer bug")
        return real(scene, **kw)

    monkeypatch.setattr(native, "render", render)
    result = run_sweep(plan_sweep(str(scene_file), [KD, IP], tmp_path / "o"), executor="local")
    (failed,) = result.failed
    assert failed["label"] == "materials.m.kd=0.75, lights[0].intensity=0.5"
    assert failed["error"].startswith("ValueError: a renderer bug (at test_sweep.py:")
    assert len(list((tmp_path / "o" / "cells").iterdir())) == 3


def test_an_interrupted_sweep_leaves_no_half_written_cell(scene_file, tmp_path, monkeypatch):
    import phongref.image as image

    out = tmp_path / "o"
    real, calls = image.write_exr, []

    def interrupted(path, img):
        calls.append(path)
        if len(calls) == 2:  # the second cell, after its PNG
            raise KeyboardInterrupt
        real(path, img)

    monkeypatch.setattr(image, "write_exr", interrupted)
    with pytest.raises(KeyboardInterrupt):
        run_sweep(plan_sweep(str(scene_file), [KD, IP], out), executor="local")
    (whole,) = (out / "cells").iterdir()  # the first cell, whole; nothing of the second, no .tmp- folder
    assert sorted(p.name for p in whole.iterdir()) == ["cell.json", "native.exr", "native.png"]
    monkeypatch.setattr(image, "write_exr", real)
    # A folder left by a worker that was killed while writing (its pid is gone) is cleared.
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True,
                          text=True, check=True).stdout.strip()
    stale = out / "cells" / f".tmp-{'0' * 20}-{platform.node()}-{dead}-abc123"
    stale.mkdir()
    (stale / "native.png").write_bytes(b"half")
    result = run_sweep(plan_sweep(str(scene_file), [KD, IP], out), executor="local")
    assert (result.rendered, result.skipped) == (3, 1) and not result.failed
    assert not stale.exists() and len(list((out / "cells").iterdir())) == 4


def test_both_renderers_compared_in_each_worker(scene_file, tmp_path):
    result = run_sweep(plan_sweep(str(scene_file), ["materials.m.kd=0.25,0.75"], tmp_path / "o",
                                  renderer="both"), workers=2)
    assert not result.failed and not result.comparisons_failed
    for record in result.records:
        assert record["passed"] is True and record["variant"] in ("llvm_ad_rgb", "scalar_rgb")
        assert 0 <= record["metrics"]["max_rel"] < 1e-5
        kd = record["params"][0][1]
        expected, clear = closed_form(kd, 1.0)
        for role in ("native", "mitsuba"):
            image = cell_image(tmp_path / "o", record, role)
            np.testing.assert_allclose(image[clear, 0], expected[clear], atol=2e-6)
    assert "max_rel" in (tmp_path / "o" / "index.html").read_text()


# --------------------------------------------------------------------------
# A cluster started outside phongref


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout=15)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=5)


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    """A scheduler and two single-thread worker processes started outside phongref, in a folder of their
    own (not this one): ``(address, worker pids)``, shared by this module's tests."""
    from distributed import Client

    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    dask = [sys.executable, "-m", "dask"]
    procs, worker_pids = [], set()
    elsewhere = tmp_path_factory.mktemp("workers-cwd")
    try:
        procs.append(subprocess.Popen([*dask, "scheduler", "--host", "127.0.0.1", "--port", str(port),
                                       "--no-dashboard"], cwd=elsewhere, stdout=subprocess.DEVNULL,
                                      stderr=(elsewhere / "scheduler.log").open("w")))
        procs.append(subprocess.Popen([*dask, "worker", address, "--nworkers", "2", "--nthreads", "1",
                                       "--no-dashboard"], cwd=elsewhere, stdout=subprocess.DEVNULL,
                                      stderr=(elsewhere / "worker.log").open("w")))
        deadline = time.monotonic() + 60
        with Client(address, timeout=30) as client:
            client.wait_for_workers(2, timeout=max(1.0, deadline - time.monotonic()))
            worker_pids = set(client.run(os.getpid).values())
            assert set(client.run(os.getcwd).values()) == {str(elsewhere)}
        yield address, worker_pids
    finally:
        for proc in reversed(procs):  # the workers first, then the scheduler
            _stop(proc)
        for pid in worker_pids:  # a worker process its nanny failed to end
            try:
                os.kill(pid, 9)
            except ProcessLookupError:
                pass


def test_a_sweep_on_a_cluster_started_outside_phongref(cluster, scene_file, tmp_path, capsys):
    address, worker_pids = cluster
    out = tmp_path / "o"
    rc = main(["sweep", str(scene_file), "--param", KD, "--param", IP, "-o", str(out), "--scheduler", address])
    captured = capsys.readouterr()
    assert rc == 0, captured.err
    assert f"4 rendered by the cluster at {address} (2 workers)" in captured.out
    summary = json.loads((out / "sweep.json").read_text())
    records = [json.loads((out / "cells" / c["key"] / "cell.json").read_text()) for c in summary["cells"]]
    assert {r["pid"] for r in records} <= worker_pids
    for r in records:
        (_, kd), (_, ip) = r["params"]
        expected, clear = closed_form(kd, ip)
        np.testing.assert_allclose(cell_image(out, r)[clear, 1], expected[clear], atol=2e-6)


def test_two_sweeps_on_one_cluster_that_share_cells_each_render_their_own(cluster, scene_file, tmp_path,
                                                                          capsys):
    """Sweep A's cells are still held on the cluster (its client is mid-run) when sweep B, into another
    folder, sends the same cells: B must render them into its folder, not be handed A's."""
    from distributed import Client

    from phongref.sweep.execute import _dask_runner

    address, _ = cluster
    a = plan_sweep(str(scene_file), [KD], tmp_path / "a")
    with Client(address, timeout=30) as client:
        running = _dask_runner(client)(a.tasks)
        try:
            task, record = next(running)
            assert record["status"] == "ok"
            rc = main(["sweep", str(scene_file), "--param", KD, "-o", str(tmp_path / "b"), "--scheduler", address])
            captured = capsys.readouterr()
            assert rc == 0, captured.err
            assert "2 cells: 2 rendered by the cluster" in captured.out
        finally:
            running.close()
    b = plan_sweep(str(scene_file), [KD], tmp_path / "b")
    assert [t.key for t in b.tasks] == [t.key for t in a.tasks]  # the same cells: resumable by content
    for t in b.tasks:
        assert (tmp_path / "b" / "cells" / t.key / "native.exr").is_file()


TEXMESH = """\
[render]
width = 16
height = 12

[camera]
origin = [0.0, 0.0, 5.0]
target = [0.0, 0.0, 0.0]
up = [0.0, 1.0, 0.0]

[[lights]]
type = "point"
position = [0.0, 0.0, 5.0]
intensity = 1.0

[materials.wood]
kd = 0.5
Od = { bitmap = "tex/wood.exr" }

[[objects]]
type = "sphere"
center = [0.0, 0.0, 0.0]
radius = 1.0
material = "wood"

[[objects]]
type = "mesh"
file = "tri.obj"
material = "wood"
"""
TRIANGLE = "v -1 -1 -2\nv 1 -1 -2\nv 0 1 -2\nvt 0 0\nvt 1 0\nvt 0 1\nf 1/1 2/2 3/3\n"


def texmesh(folder: Path, seed: int = 0) -> Path:
    """A scene whose texture and mesh are named relative to it."""
    from phongref.image import write_exr

    (folder / "tex").mkdir(parents=True, exist_ok=True)
    write_exr(folder / "tex" / "wood.exr", np.random.default_rng(seed).random((4, 4, 3)).astype(np.float32))
    (folder / "tri.obj").write_text(TRIANGLE)
    (folder / "texmesh.toml").write_text(TEXMESH)
    return folder / "texmesh.toml"


def test_relative_scene_files_on_workers_started_in_another_folder(cluster, tmp_path, monkeypatch, capsys):
    """cd sc && phongref sweep texmesh.toml …: the workers (their cwd elsewhere) read sc's texture and mesh."""
    address, _ = cluster
    texmesh(tmp_path / "sc")
    monkeypatch.chdir(tmp_path / "sc")
    rc = main(["sweep", "texmesh.toml", "--param", "materials.wood.kd=0.3,0.9", "-o", "out", "--scheduler",
               address])
    captured = capsys.readouterr()
    assert rc == 0, captured.err
    assert "2 cells: 2 rendered by the cluster" in captured.out
    plan = plan_sweep("texmesh.toml", ["materials.wood.kd=0.3,0.9"], "out")
    here = parse_scene(tomllib.loads((tmp_path / "sc" / "texmesh.toml").read_text()),
                       str(tmp_path / "sc" / "texmesh.toml"))
    for task in plan.tasks:
        assert task.data["materials"]["wood"]["Od"]["bitmap"] == str(tmp_path / "sc" / "tex" / "wood.exr")
        assert task.data["objects"][1]["file"] == str(tmp_path / "sc" / "tri.obj")
        assert Path(task.source).is_absolute()
        assert read_exr(Path("out") / "cells" / task.key / "native.exr").max() > 0
    assert np.array_equal(parse_scene(plan.tasks[0].data, "elsewhere.toml").materials["wood"].Od.data,
                          here.materials["wood"].Od.data)


def test_workers_that_do_not_see_a_scene_file_are_refused_before_any_cell():
    from phongref.sweep.execute import worker_check

    answer = worker_check("/", "no-probe", ("/nonexistent/wood.exr", __file__))
    assert answer["missing"] == ["/nonexistent/wood.exr"] and not answer["sees_output"]


# --------------------------------------------------------------------------
# Resuming, races, choosing the cluster, and the page's details


def test_an_edited_texture_or_mesh_renders_its_cells_again(tmp_path):
    scene = texmesh(tmp_path / "sc")
    spec = ["materials.wood.kd=0.3,0.9"]
    first = run_sweep(plan_sweep(str(scene), spec, tmp_path / "o"), executor="local")
    assert first.rendered == 2 and not first.failed
    assert run_sweep(plan_sweep(str(scene), spec, tmp_path / "o"), executor="local").skipped == 2
    texmesh(tmp_path / "sc", seed=1)  # the same names, another texture
    second = run_sweep(plan_sweep(str(scene), spec, tmp_path / "o"), executor="local")
    assert (second.rendered, second.skipped) == (2, 0)
    for old, new in zip(first.records, second.records, strict=True):
        assert old["key"] != new["key"]
        assert not np.array_equal(read_exr(tmp_path / "o" / "cells" / old["key"] / "native.exr"),
                                  read_exr(tmp_path / "o" / "cells" / new["key"] / "native.exr"))
    keys = [t.key for t in plan_sweep(str(scene), spec, tmp_path / "o").tasks]
    (tmp_path / "sc" / "tri.obj").write_text(TRIANGLE.replace("v 0 1 -2", "v 0 0.5 -2"))
    assert not set(keys) & {t.key for t in plan_sweep(str(scene), spec, tmp_path / "o").tasks}


def test_the_loser_of_two_runs_putting_one_cell_in_place_leaves_no_temporary_folder(scene_file, tmp_path,
                                                                                    monkeypatch):
    import shutil

    import phongref.image as image
    from phongref.sweep.cell import render_cell

    plan = plan_sweep(str(scene_file), [KD], tmp_path / "o")
    task = plan.tasks[0]
    cells = tmp_path / "o" / "cells"
    theirs = render_cell(task)  # the other run's cell, kept aside until our render is under way
    shutil.move(cells / task.key, tmp_path / "theirs")
    real = image.write_png

    def other_run_finishes_first(path, img, encoding="srgb"):
        if not (cells / task.key).exists():
            shutil.copytree(tmp_path / "theirs", cells / task.key)
        real(path, img, encoding)

    monkeypatch.setattr(image, "write_png", other_run_finishes_first)
    record = render_cell(task)
    assert sorted(p.name for p in cells.iterdir()) == [task.key]  # no .tmp- folder of ours
    assert record["status"] == "ok" and record["finished"] == theirs["finished"]  # theirs stands


def test_workers_0_wins_over_the_environment_and_its_errors_name_it(scene_file, tmp_path, monkeypatch,
                                                                    capsys):
    import distributed  # noqa: F401 - imported before the variable is set: dask's config reads it once

    from phongref.sweep.execute import SCHEDULER_ENV

    monkeypatch.setenv(SCHEDULER_ENV, "tcp://127.0.0.1:9")  # nothing there
    rc = main(["sweep", str(scene_file), "--param", KD, "-o", str(tmp_path / "local"), "--workers", "0"])
    assert rc == 0 and "2 rendered by this process" in capsys.readouterr().out
    monkeypatch.setenv(SCHEDULER_ENV, "no-port-here")
    for argv, words in [
        ([], f"${SCHEDULER_ENV}=no-port-here: cannot connect to a Dask scheduler there"),
        (["--scheduler", "tcp://"], "--scheduler tcp://: cannot connect"),
        (["--scheduler", ""], "--scheduler: an empty address"),
        (["--scheduler", " "], "--scheduler: an empty address"),
    ]:
        out = tmp_path / "deep" / "o"
        rc = main(["sweep", str(scene_file), "--param", KD, "-o", str(out), *argv])
        err = capsys.readouterr().err.strip()
        assert rc == 2 and len(err.splitlines()) == 1 and words in err, err
        assert not (tmp_path / "deep").exists()  # no empty DIR/cells (nor DIR) left behind


def test_the_row_axis_arrow_points_the_way_its_values_grow(swept):
    plan, _ = swept
    page = (plan.out / "index.html").read_text()
    assert "materials.m.kd →" in page  # columns: left to right
    assert "lights[0].intensity →" not in page  # rotated, it pointed up
    assert '<span class="key">lights[0].intensity</span><span class="arrow">↓</span>' in page


def test_a_dashboard_port_in_use_gives_no_warning_of_several_lines(scene_file, tmp_path, capsys):
    """Dask's "Port 8787 is already in use.\\nPerhaps …" was printed with its newlines escaped."""
    busy = socket.socket()
    try:
        try:
            busy.bind(("", 8787))
            busy.listen()
        except OSError:
            pass  # in use already: as good
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            rc = main(["sweep", str(scene_file), "--param", "materials.m.kd=0.5", "-o", str(tmp_path / "o"),
                       "--workers", "1"])
    finally:
        busy.close()
    assert rc == 0, capsys.readouterr().err
    said = [str(w.message) for w in caught]
    assert not [m for m in said if "\n" in m or "8787" in m], said


def test_a_folder_whose_sweep_json_is_junk_is_refused_as_such(scene_file, tmp_path):
    out = tmp_path / "o"
    out.mkdir()
    (out / "index.html").write_text("<p>mine</p>")
    with pytest.raises(PhongrefError, match=r"\(no sweep.json\)"):
        plan_sweep(str(scene_file), [KD], out)
    (out / "sweep.json").write_text("{junk")
    with pytest.raises(PhongrefError, match=r"\(its sweep.json is unreadable: Expecting"):
        plan_sweep(str(scene_file), [KD], out)
    (out / "sweep.json").write_text('{"phongref": "report"}')
    with pytest.raises(PhongrefError, match=r"\(its sweep.json is not a sweep's\)"):
        plan_sweep(str(scene_file), [KD], out)


def test_a_key_the_scene_ignores_is_warned_about_once(scene_file, tmp_path):
    with pytest.warns(SceneWarning) as caught:
        plan_sweep(str(scene_file), ["materials.m.ior=1.2,1.5", "camera.fov=20,30"], tmp_path / "o")
    (w,) = [w for w in caught if issubclass(w.category, SceneWarning)]
    assert str(w.message) == (
        "materials.m.ior changes nothing that is rendered (the local integrator traces no reflected or "
        "refracted rays; set render.integrator = \"whitted\" to see them): the cells along it are the same scene")
    with pytest.warns(SceneWarning, match="every cell of this sweep is the same scene: materials.m.ior"):
        plan_sweep(str(scene_file), ["materials.m.ior=1.2,1.5"], tmp_path / "o")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        plan_sweep(str(scene_file), [KD, IP], tmp_path / "o")  # every cell its own scene: no warning
