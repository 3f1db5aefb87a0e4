"""``phongref check`` (an outside renderer's image against a setup) and ``phongref show``.

The calibration cases fix what the INDEPENDENT thresholds must tell apart:
phongref's own render at another spp (only antialiasing differs) and a PNG
round trip pass; kd or a light 5 % off, a missing shadow and a mirrored
image fail.
"""

from __future__ import annotations

import dataclasses
import json
import re
import struct
import sys
import zlib
from pathlib import Path

import numpy as np
import OpenEXR
import pytest
from PIL import Image

from phongref import parse_scene, setups
from phongref.cli import main
from phongref.compare.check import block_size, check_image, read_image
from phongref.compare.thresholds import INDEPENDENT
from phongref.image import to_display, write_exr, write_png
from phongref.native import render

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

SIZE = 64


def scene_at(name: str, width: int = SIZE, **render_changes):
    """A setup at ``width`` pixels wide (its own aspect ratio)."""
    s = setups.load(name)
    height = round(width * s.render.height / s.render.width)
    return s.with_render(width=width, height=height, **render_changes)


def scaled(scene, kd: float = 1.0, light: float = 1.0):
    """The scene with every kd and every light's intensity scaled."""
    materials = {k: dataclasses.replace(m, kd=m.kd * kd) for k, m in scene.materials.items()}
    lights = tuple(dataclasses.replace(li, intensity=tuple(c * light for c in li.intensity))
                   for li in scene.lights)
    return dataclasses.replace(scene, materials=materials, lights=lights)


def exr(tmp_path: Path, image: np.ndarray, name: str = "mine.exr") -> Path:
    path = tmp_path / name
    write_exr(path, image)
    return path


def run_cli(argv, capsys) -> tuple[int, str, str]:
    try:
        rc = main([str(a) for a in argv])
    except SystemExit as exc:  # argparse usage errors
        rc = exc.code
    out = capsys.readouterr()
    return rc, out.out, out.err


# --------------------------------------------------------------------------
# Calibration: what must pass, what must fail


@pytest.mark.parametrize("name", ["phong", "shadows", "multiple_lights", "diffuse_ambient"])
@pytest.mark.parametrize("spp", [1, 16])
def test_other_spp_passes(tmp_path, name, spp):
    """Only antialiasing differs between phongref at 1 or 16 spp and its 4-spp reference."""
    path = exr(tmp_path, render(scene_at(name, spp=spp)))
    result = check_image(path, name)
    assert result.reference.kind == "native"
    assert result.passed, [c.describe() for c in result.failures]


@pytest.mark.parametrize("name", ["phong", "shadows", "multiple_lights"])
def test_png_round_trip_passes(tmp_path, name):
    path = tmp_path / "mine.png"
    write_png(path, render(scene_at(name)))
    result = check_image(path, name)
    assert result.kind == "PNG 8-bit (sRGB)"
    assert result.passed, [c.describe() for c in result.failures]
    assert result.metrics.fail_percent_aa == 0


def test_stored_reference_used_at_the_setups_size(tmp_path):
    scene = setups.load("phong").with_render(spp=1)
    result = check_image(exr(tmp_path, render(scene)), "phong")
    assert result.reference.kind == "stored" and result.reference.path.endswith("phong.exr")
    assert "stored Mitsuba render" in result.reference.description
    assert result.passed, [c.describe() for c in result.failures]


def test_scene_file_is_rendered_not_stored(tmp_path):
    """A TOML file named like a setup may be edited: it never takes the stored image."""
    toml = tmp_path / "phong.toml"
    toml.write_text(setups.path("phong").read_text(encoding="utf-8"), encoding="utf-8")
    scene = setups.load("phong").with_render(spp=1)
    result = check_image(exr(tmp_path, render(scene)), str(toml))
    assert result.reference.kind == "native" and result.passed


@pytest.mark.parametrize("name,kd,light", [
    ("phong", 1.05, 1.0), ("phong", 0.95, 1.0), ("diffuse", 1.05, 1.0), ("shadows", 0.95, 1.0),
    ("phong", 1.0, 1.05), ("phong_coloured", 1.0, 1.05), ("shadows", 1.0, 1.05),
])
def test_five_percent_off_fails(tmp_path, name, kd, light):
    path = exr(tmp_path, render(scaled(scene_at(name), kd=kd, light=light)))
    result = check_image(path, name)
    assert not result.passed
    assert "bias_percent" in {c.threshold.metric for c in result.failures}


def test_missing_shadow_fails(tmp_path):
    path = exr(tmp_path, render(scene_at("shadows", shadows=False)))
    result = check_image(path, "shadows")
    failed = {c.threshold.metric for c in result.failures}
    assert {"fail_percent_aa", "bias_percent"} <= failed


@pytest.mark.parametrize("name", ["phong", "shadows", "depth_cue"])
def test_mirrored_image_fails(tmp_path, name):
    image = render(scene_at(name))
    result = check_image(exr(tmp_path, image[:, ::-1]), name)
    assert not result.passed
    assert "fail_percent_aa" in {c.threshold.metric for c in result.failures}


def test_every_independent_threshold_is_checked(tmp_path):
    result = check_image(exr(tmp_path, render(scene_at("phong"))), "phong")
    assert [c.threshold.metric for c in result.checks] == list(INDEPENDENT)
    assert all(t.reason for t in INDEPENDENT.values())


# --------------------------------------------------------------------------
# The worst region


@pytest.mark.parametrize("spp", [1, 4])
def test_worst_region_holds_an_injected_patch(tmp_path, spp):
    image = render(scene_at("phong", 96, spp=spp)).copy()
    top, left = 30, 52
    image[top:top + 10, left:left + 10] += 0.1
    result = check_image(exr(tmp_path, image), "phong")
    region = result.region
    assert region.size == block_size(96, 96) == 12
    (r0, r1), (c0, c1) = region.rows, region.cols
    assert r0 <= top and top + 9 <= r1 and c0 <= left and left + 9 <= c1
    assert region.fail_pixels == 100
    assert region.max_error == pytest.approx(0.1, abs=0.02)


def test_block_size():
    assert [block_size(s, s) for s in (16, 32, 64, 96, 128, 1024)] == [4, 4, 8, 12, 16, 16]
    assert block_size(48, 1000) == 6


# --------------------------------------------------------------------------
# Input formats


def png16(path: Path, codes: np.ndarray) -> None:
    """Write 16-bit RGB(A) PNG codes, cycling through all five row filters."""
    h, w, c = codes.shape
    bpp = 2 * c
    rows = np.frombuffer(codes.astype(">u2").tobytes(), np.uint8).reshape(h, w * bpp).astype(np.int64)
    body, prev = bytearray(), np.zeros(w * bpp, np.int64)
    for y in range(h):
        line = rows[y]
        a = np.concatenate([np.zeros(bpp, np.int64), line[:-bpp]])
        b = prev
        cc = np.concatenate([np.zeros(bpp, np.int64), prev[:-bpp]])
        p = a + b - cc
        pa, pb, pc = np.abs(p - a), np.abs(p - b), np.abs(p - cc)
        paeth = np.where((pa <= pb) & (pa <= pc), a, np.where(pb <= pc, b, cc))
        kind = y % 5
        pred = [0, a, b, (a + b) // 2, paeth][kind]
        body += bytes([kind]) + ((line - pred) % 256).astype(np.uint8).tobytes()
        prev = line

    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    ihdr = struct.pack(">IIBBBBB", w, h, 16, 6 if c == 4 else 2, 0, 0, 0)
    path.write_bytes(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(bytes(body)))
                     + chunk(b"IEND", b""))


@pytest.mark.parametrize("channels", [3, 4])
def test_png16_decoded_exactly(tmp_path, channels):
    rng = np.random.default_rng(7)
    codes = rng.integers(0, 65536, size=(20, 17, channels), dtype=np.uint16)
    png16(tmp_path / "a.png", codes)
    loaded = read_image(tmp_path / "a.png")
    import colour

    expected = colour.cctf_decoding(codes[..., :3] / 65535.0, function="sRGB")
    np.testing.assert_allclose(loaded.image, expected, rtol=1e-6, atol=1e-7)
    assert loaded.kind == "PNG 16-bit (sRGB)"
    assert any("alpha" in n for n in loaded.notes) == (channels == 4)


def test_png16_render_passes(tmp_path):
    image = render(scene_at("phong", spp=1))
    codes = np.round(to_display(image) * 65535).astype(np.uint16)
    png16(tmp_path / "mine.png", codes)
    result = check_image(tmp_path / "mine.png", "phong")
    assert result.kind == "PNG 16-bit (sRGB)" and result.passed


def test_rgba_png_drops_alpha(tmp_path):
    display = np.round(to_display(render(scene_at("phong"))) * 255).astype(np.uint8)
    rgba = np.concatenate([display, np.full(display.shape[:2] + (1,), 128, np.uint8)], axis=-1)
    Image.fromarray(rgba, mode="RGBA").save(tmp_path / "mine.png")
    result = check_image(tmp_path / "mine.png", "phong")
    assert result.passed and any("alpha channel ignored" in n for n in result.notes)


def test_rgba_exr_drops_alpha(tmp_path):
    image = render(scene_at("phong"))
    rgba = np.concatenate([image, np.ones(image.shape[:2] + (1,), np.float32)], axis=-1)
    path = tmp_path / "mine.exr"
    OpenEXR.File({"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage},
                 {"RGBA": rgba}).write(str(path))
    result = check_image(path, "phong")
    assert result.passed and any("alpha channel ignored" in n for n in result.notes)


def test_png_compared_with_clamped_reference(tmp_path):
    """multiple_lights exceeds 1: a PNG is compared with the clamped reference, and says so."""
    path = tmp_path / "mine.png"
    write_png(path, render(scene_at("multiple_lights")))
    result = check_image(path, "multiple_lights")
    assert result.passed and any("clamped to [0, 1]" in n for n in result.notes)
    assert float(result.compared_reference.max()) <= 1


# --------------------------------------------------------------------------
# The command line: text, JSON, report, exit codes


def test_cli_text_pass_and_fail(tmp_path, capsys):
    good = exr(tmp_path, render(scene_at("phong", spp=1)), "good.exr")
    rc, out, _ = run_cli(["check", good, "--against", "phong"], capsys)
    assert rc == 0 and out.strip().splitlines()[-1] == "PASS"
    assert "reference: phongref's native render of phong at 64x64, 4 spp" in out
    assert "worst region: rows" in out
    for metric in INDEPENDENT:
        assert re.search(rf"^\s+{metric}\s", out, re.MULTILINE)
    bad = exr(tmp_path, render(scaled(scene_at("phong"), kd=1.05)), "bad.exr")
    rc, out, _ = run_cli(["check", bad, "--against", "phong"], capsys)
    assert rc == 1 and out.strip().splitlines()[-1].startswith("FAIL")
    assert "why this threshold" in out


def test_cli_json_shape(tmp_path, capsys):
    path = exr(tmp_path, render(scene_at("phong")))  # the reference itself: PSNR is infinite
    rc, out, _ = run_cli(["check", path, "--against", "phong", "--json"], capsys)
    assert rc == 0
    data = json.loads(out)
    assert {"image", "format", "width", "height", "against", "setup", "passed", "reference",
            "fail_level", "notes", "checks", "metrics", "worst_region", "report"} <= set(data)
    assert data["passed"] is True and data["report"] is None
    assert data["width"] == data["height"] == SIZE and data["fail_level"] == 0.016
    assert data["reference"]["kind"] == "native"
    assert [c["metric"] for c in data["checks"]] == list(INDEPENDENT)
    assert all({"metric", "op", "threshold", "measured", "passed", "reason"} <= set(c)
               for c in data["checks"])
    assert data["metrics"]["raw"]["psnr"] == "inf"  # non-finite numbers as strings
    region = data["worst_region"]
    assert len(region["rows"]) == 2 and len(region["cols"]) == 2
    assert region["rows"][1] - region["rows"][0] + 1 == region["size"]


def test_cli_report_is_self_contained(tmp_path, capsys):
    image = render(scene_at("shadows", spp=1)).copy()
    image[20:30, 30:40] += 0.2
    path = exr(tmp_path, image, "a<b>.exr")
    out_dir = tmp_path / "rep"
    rc, out, _ = run_cli(["check", path, "--against", "shadows", "--report", out_dir], capsys)
    assert rc in (0, 1) and f"wrote {out_dir / 'index.html'}" in out
    html = (out_dir / "index.html").read_text(encoding="utf-8")
    links = re.findall(r'(?:src|href)="([^"]+)"', html)
    assert len(links) == 4
    for link in links:
        assert (out_dir / link).is_file(), link
    assert "a&lt;b&gt;.exr" in html and "a<b>.exr" not in html  # autoescaped
    assert html.count('class="box"') == 4 and re.search(r'id="verdict">(PASS|FAIL)<', html)
    for metric in INDEPENDENT:
        assert f"<td>{metric}</td>" in html
    # A second run replaces the page and keeps one run folder.
    run_cli(["check", path, "--against", "shadows", "--report", out_dir], capsys)
    assert len([p for p in out_dir.iterdir() if p.is_dir()]) == 1


def _one_line_error(rc, err, *words):
    lines = err.strip().splitlines()
    assert rc == 2, err
    assert len(lines) == 1 and lines[0].startswith("phongref: error:"), lines
    assert "Traceback" not in err
    for w in words:
        assert w in lines[0], (w, lines[0])


def _bad_inputs(tmp_path: Path) -> dict[str, tuple[Path, tuple[str, ...]]]:
    good = render(scene_at("phong"))
    nan = good.copy()
    nan[3, 5, 1] = np.nan
    neg = good.copy()
    neg[7, 2, 0] = -0.01
    cases = {}
    cases["missing"] = (tmp_path / "nope.exr", ("nope.exr", "no such image file"))
    (tmp_path / "dir.exr").mkdir()
    cases["directory"] = (tmp_path / "dir.exr", ("dir.exr", "a directory"))
    (tmp_path / "a.jpg").write_bytes(b"\xff\xd8\xff")
    cases["jpeg"] = (tmp_path / "a.jpg", ("a.jpg", "unsupported image type .jpg"))
    (tmp_path / "text.png").write_text("not an image")
    cases["not-png"] = (tmp_path / "text.png", ("text.png", "not a readable PNG image"))
    write_png(tmp_path / "whole.png", good)
    (tmp_path / "cut.png").write_bytes((tmp_path / "whole.png").read_bytes()[:60])
    cases["truncated-png"] = (tmp_path / "cut.png", ("cut.png", "not a readable PNG image"))
    Image.fromarray(np.zeros((32, 32), np.uint8), mode="L").save(tmp_path / "grey.png")
    cases["greyscale"] = (tmp_path / "grey.png", ("grey.png", "greyscale"))
    cases["nan"] = (exr(tmp_path, nan, "nan.exr"), ("nan.exr", "NaN", "row 3, column 5"))
    cases["negative"] = (exr(tmp_path, neg, "neg.exr"), ("neg.exr", "negative", "row 7, column 2"))
    OpenEXR.File({"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage},
                 {"Y": good[..., 0].copy()}).write(str(tmp_path / "y.exr"))
    cases["luminance-exr"] = (tmp_path / "y.exr", ("y.exr", "channels Y", "R, G and B"))
    (tmp_path / "junk.exr").write_bytes(b"junk")
    cases["junk-exr"] = (tmp_path / "junk.exr", ("junk.exr", "not a readable"))
    cases["tiny"] = (exr(tmp_path, good[:8, :8], "tiny.exr"), ("tiny.exr", "too small"))
    return cases


BAD = ["missing", "directory", "jpeg", "not-png", "truncated-png", "greyscale", "nan", "negative", "luminance-exr",
       "junk-exr", "tiny"]


@pytest.mark.parametrize("case", BAD)
def test_cli_bad_image_one_line_exit_2(tmp_path, capsys, case):
    path, words = _bad_inputs(tmp_path)[case]
    rc, out, err = run_cli(["check", path, "--against", "phong"], capsys)
    _one_line_error(rc, err, *words)
    assert out == ""


def test_cli_bad_setup_and_usage(tmp_path, capsys):
    path = exr(tmp_path, render(scene_at("phong")))
    _one_line_error(*run_cli(["check", path, "--against", "no_such_setup"], capsys)[::2],
                    "no_such_setup")
    bad_toml = tmp_path / "bad.toml"
    bad_toml.write_text("[camera]\nfov = -1\n")
    _one_line_error(*run_cli(["check", path, "--against", bad_toml], capsys)[::2], "bad.toml")
    rc, _, err = run_cli(["check", path], capsys)  # --against is required
    assert rc == 2 and len(err.strip().splitlines()) == 1 and "--against" in err


def test_cli_report_dir_unwritable(tmp_path, capsys):
    path = exr(tmp_path, render(scene_at("phong")))
    blocker = tmp_path / "file"
    blocker.write_text("x")
    _one_line_error(*run_cli(["check", path, "--against", "phong", "--report", blocker / "sub"],
                             capsys)[::2])


# --------------------------------------------------------------------------
# phongref show


@pytest.mark.parametrize("name", setups.names())
def test_show_parses_as_the_same_scene(capsys, name):
    rc, out, err = run_cli(["show", name], capsys)
    assert rc == 0 and err == ""
    text = setups.path(name).read_text(encoding="utf-8")
    # Unchanged, except that a mesh file is named by its absolute path (the TOML works anywhere).
    relative = re.compile(r'\b(file|bitmap|normal_map) = "(?!/)[^"]*"')
    same = [a == b or (relative.search(a) and relative.sub("", a) == re.sub(r'\b(file|bitmap|normal_map) = "/[^"]*"', "", b))
            for a, b in zip(text.splitlines(), out.splitlines(), strict=True)]
    assert all(same) and (out == text) == (relative.search(text) is None)
    shown = parse_scene(tomllib.loads(out))
    loaded = setups.load(name)
    # Meshes hold arrays (compared by identity as dataclasses): compare them by value.
    for a, b in zip(shown.objects, loaded.objects, strict=True):
        if getattr(a, "type", "") == "mesh":
            for field in ("vertices", "faces", "normals"):
                np.testing.assert_array_equal(getattr(a, field), getattr(b, field))
            assert (a.material, a.shading, a.steps) == (b.material, b.shading, b.steps)
            assert Path(a.source).resolve() == Path(b.source).resolve()
        else:
            assert a == b
    assert dataclasses.replace(shown, source=loaded.source, objects=()) == dataclasses.replace(loaded, objects=())


def test_show_unknown_name(capsys):
    _one_line_error(*run_cli(["show", "no_such_setup"], capsys)[::2], "no_such_setup")


def test_an_exr_too_large_is_refused_from_its_header(tmp_path, capsys):
    import OpenEXR

    path = tmp_path / "wide.exr"
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    OpenEXR.File(header, {"RGB": np.zeros((17, 16385, 3), np.float32)}).write(str(path))
    rc, _, err = run_cli(["check", str(path), "--against", "phong"], capsys)
    _one_line_error(rc, err, "16385x17 pixels", "at most 16384")
