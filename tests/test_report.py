"""phongref compare / report / gallery: exit codes, JSON, report folder, atomicity."""

import json
import re
import shutil

import numpy as np
import pytest

from phongref import references, setups
from phongref.cli import main
from phongref.compare import thresholds
from phongref.image import read_exr, write_exr


def run(argv, capsys):
    rc = main(argv)
    out = capsys.readouterr()
    return rc, out.out, out.err


def test_compare_all_pass_against_references(capsys):
    rc, out, _ = run(["compare"], capsys)
    assert rc == 0
    assert f"{len(setups.names())} passed, 0 failed" in out


@pytest.fixture
def broken_reference(tmp_path, monkeypatch):
    """A copy of reference/ whose phong image is 1 % too bright."""
    root = tmp_path / "reference"
    shutil.copytree(references.reference_dir(), root)
    img = references.image_path("phong", root)
    write_exr(img, read_exr(img) * 1.01)
    monkeypatch.setenv(references.ENV_DIR, str(root))
    return root


def test_compare_reports_a_failure_and_exits_1(broken_reference, capsys):
    rc, out, _ = run(["compare", "phong", "diffuse"], capsys)
    assert rc == 1
    assert re.search(r"^phong .*FAIL$", out, re.M) and re.search(r"^diffuse .*PASS$", out, re.M)
    assert "max_rel" in out and "would pass at <=" in out
    rc, out, _ = run(["compare", "phong", "--json"], capsys)
    data = json.loads(out)
    assert rc == 1 and data["passed"] is False and data["against"] == "reference"
    (res,) = data["results"]
    failing = {c["metric"]: c for c in res["checks"] if not c["passed"]}
    # Against a reference 1.01× too bright, the worst error is 0.01 of the
    # brightest pixel, over a maximum 1.01× too high: max_rel = 0.01/1.01.
    assert res["metrics"]["max_rel"] == pytest.approx(0.01 / 1.01, rel=1e-3)
    assert failing["max_rel"]["measured"] > failing["max_rel"]["threshold"]
    assert failing["max_rel"]["measured"] <= failing["max_rel"]["would_pass_at"] <= 0.01 / 1.01 * 1.001


def test_compare_against_fresh_mitsuba_json(capsys):
    rc, out, _ = run(["compare", "blinn", "--against", "mitsuba", "--json"], capsys)
    data = json.loads(out)
    assert rc == 0 and data["passed"] and data["mitsuba_variant"] in ("llvm_ad_rgb", "scalar_rgb")


def test_compare_input_errors_exit_2(tmp_path, monkeypatch, capsys):
    rc, _, err = run(["compare", "no_such_setup"], capsys)
    assert rc == 2 and "neither a built-in setup nor a scene file" in err
    monkeypatch.setenv(references.ENV_DIR, str(tmp_path))
    rc, _, err = run(["compare", "phong"], capsys)
    assert rc == 2 and "no stored reference image" in err and len(err.strip().splitlines()) == 1


def test_report_folder(tmp_path, monkeypatch, capsys):
    # Make one setup fail, to see it listed first with the threshold that would pass.
    monkeypatch.setitem(thresholds.OVERRIDES, "diffuse", {"max_rel": (1e-12, "forced to fail in a test")})
    out = tmp_path / "reports"
    rc, stdout, _ = run(["report", "-o", str(out), "phong", "diffuse", "--no-gallery"], capsys)
    assert rc == 1 and "FAIL" in stdout
    page = (out / "index.html").read_text()
    assert page.index('data-name="diffuse"') < page.index('data-name="phong"')
    assert "would pass at" in page and "forced to fail in a test" in page
    assert "llvm_ad_rgb" in page or "scalar_rgb" in page
    # Self-contained: every image is a file beside the page, nothing from the network.
    srcs = re.findall(r'(?:src|data-a|data-b|href)="([^"#]+)"', page)
    assert srcs and not [s for s in srcs if s.startswith(("http:", "https:", "//"))]
    for s in srcs:
        assert (out / s).is_file(), s
    runs = list(out.glob("run-*"))
    assert len(runs) == 1


def test_report_escapes_html():
    from phongref.report.publish import render_template

    html = render_template("gallery.html.j2", figures=[], prefix="", back=None,
                           note="<script>alert(1)</script>", encoding="linear",
                           env={"variant": "v", "date": "d", "machine": "m"})
    assert "<script>alert(1)</script>" not in html and "&lt;script&gt;" in html


def test_interrupted_report_keeps_the_previous_one(tmp_path, monkeypatch, capsys):
    out = tmp_path / "reports"
    assert run(["report", "-o", str(out), "emissive", "--no-gallery"], capsys)[0] == 0
    before = (out / "index.html").read_text()
    (old_run,) = out.glob("run-*")

    import phongref.report.report as report

    calls = []

    def interrupted(name, **kw):
        calls.append(name)
        if len(calls) == 2:
            raise KeyboardInterrupt
        return real(name, **kw)

    real = report.compare_setup
    monkeypatch.setattr(report, "compare_setup", interrupted)
    rc, _, err = run(["report", "-o", str(out), "emissive", "ambient", "--no-gallery"], capsys)
    assert rc == 130 and "interrupted" in err
    assert (out / "index.html").read_text() == before
    assert list(out.glob("run-*")) == [old_run] and any(old_run.rglob("*.png"))
    assert not list(out.glob(".index*"))  # no half-written page left behind


def test_gallery_page(tmp_path, capsys):
    out = tmp_path / "g"
    rc, stdout, _ = run(["gallery", "kd", "-o", str(out), "--size", "24", "--spp", "1"], capsys)
    assert rc == 0, stdout
    page = (out / "index.html").read_text()
    assert "kd = 0.55" in page and "directional light" in page and "linear" in page
    (run_dir,) = out.glob("run-*")
    for name in ("kd-native.png", "kd-mitsuba.png", "diffuse_kd0.4-native.png", "diffuse_kd1-mitsuba.png"):
        assert (run_dir / name).is_file()


def test_gallery_spheres_follow_the_lecture():
    from phongref.report.gallery import figure_spheres

    kd = figure_spheres("kd", 16, 1)
    assert [s.scene.materials["sphere"].kd for s in kd] == [0.4, 0.55, 0.7, 0.85, 1.0]
    assert all(s.scene.ambient == (0.0, 0.0, 0.0) for s in kd)
    ka = figure_spheres("ka", 16, 1)
    assert [s.scene.materials["sphere"].ka for s in ka] == [0.0, 0.15, 0.30, 0.45, 0.60]
    assert all(s.scene.materials["sphere"].kd == 0.4 and s.scene.ambient == (1.0, 1.0, 1.0) for s in ka)
    spec = figure_spheres("specular", 16, 1)
    assert len(spec) == 15
    grid = {(s.row, s.col): s.scene.materials["sphere"] for s in spec}
    assert [grid[0, c].n for c in range(5)] == [3, 5, 10, 27, 200]
    assert [grid[r, 0].ks for r in range(3)] == [0.1, 0.25, 0.5]
    assert all(m.ka == 0.1 and m.kd == 0.45 for m in grid.values())


@pytest.mark.parametrize("argv, words", [
    (["gallery", "specularity"], "invalid choice"),
    (["gallery", "kd", "--spp", "3"], "perfect square"),
    (["gallery", "kd", "--size", "2"], "at least 8"),
])
def test_gallery_usage_errors(argv, words, tmp_path, capsys):
    try:
        rc = main([*argv, "-o", str(tmp_path / "g")])
    except SystemExit as exc:
        rc = exc.code
    assert rc == 2 and words in capsys.readouterr().err
    assert not (tmp_path / "g" / "index.html").exists()


def test_native_image_matches_reference_file():
    """The stored Mitsuba image of phong: its size, the oracle's value at the highlight, the native render."""
    from oracle import pixel_ray, shade_ray

    from phongref.native import render

    scene = setups.load("phong")
    ref = references.load_reference_image("phong")
    assert ref.dtype == np.float32 and ref.shape == (scene.render.height, scene.render.width, 3)
    # The brightest pixel, by the independent oracle: the mean of its k×k stratum centres.
    i, j = np.unravel_index(ref.max(axis=-1).argmax(), ref.shape[:2])
    k = scene.render.strata
    offsets = [(a + 0.5) / k for a in range(k)]
    expected = np.mean([shade_ray(scene, *pixel_ray(scene, i + b, j + a)) for b in offsets for a in offsets],
                       axis=0)
    assert expected.max() > 0.8  # inside the highlight: not black, not ambient only
    np.testing.assert_allclose(ref[i, j], expected, rtol=1e-5)
    native = render(scene)
    assert np.abs(native - ref).max() <= 1e-5 * ref.max()
