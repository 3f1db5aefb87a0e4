"""A real browser (headless Chromium) opens a generated report and a gallery from file://."""

import os
import shutil

import pytest

from phongref.report import build_report, write_gallery

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync"]

try:
    from playwright.sync_api import sync_playwright
except ImportError:  # pragma: no cover
    sync_playwright = None

pytestmark = [
    pytest.mark.skipif(sync_playwright is None, reason="playwright (the Python package) is not installed"),
    pytest.mark.skipif(CHROMIUM is None, reason="no Chromium on this machine (Debian: apt-get install chromium)"),
]


@pytest.fixture(scope="module")
def browser(tmp_path_factory):
    profile = tmp_path_factory.mktemp("chromium-profile")
    with sync_playwright() as p:
        ctx = p.chromium.launch_persistent_context(str(profile), executable_path=CHROMIUM, args=FLAGS,
                                                   headless=True)
        yield ctx
        ctx.close()


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    out = tmp_path_factory.mktemp("reports")
    page, _ = build_report(out, ["phong", "shadows", "emissive"], galleries=False)
    gallery_page, _ = write_gallery("kd", out / "gallery", size=32, spp=1)
    return page, gallery_page


def open_page(browser, path):
    page = browser.new_page()
    errors = []
    page.on("console", lambda msg: errors.append(msg.text) if msg.type == "error" else None)
    page.on("pageerror", lambda exc: errors.append(str(exc)))
    page.goto(path.resolve().as_uri())
    page.wait_for_load_state("load")
    return page, errors


def assert_images_decoded(page):
    sizes = page.eval_on_selector_all("img", "imgs => imgs.map(i => [i.getAttribute('src'), i.naturalWidth])")
    assert sizes
    undecoded = [src for src, w in sizes if not w]
    assert not undecoded, f"images not decoded: {undecoded}"


def test_report_in_a_browser(browser, report):
    page, errors = open_page(browser, report[0])
    assert_images_decoded(page)
    flip = page.locator("section.row[data-name=phong] figure.flip img")
    before = flip.get_attribute("src")
    page.mouse.move(0, 0)
    flip.click()
    page.mouse.move(0, 0)  # leave: the clicked state stays
    after = flip.get_attribute("src")
    assert before.endswith("phong-native.png") and after.endswith("phong-mitsuba.png")
    assert page.locator("section.row[data-name=phong] .which").inner_text() == "Mitsuba"
    rows = page.locator("section.row")
    assert rows.count() == 3
    page.fill("#filter", "shadow")
    visible = [r.get_attribute("data-name") for r in rows.all() if r.is_visible()]
    assert visible == ["shadows"]
    page.fill("#filter", "no such setup at all")
    assert page.locator("#no-match").is_visible()
    page.fill("#filter", "")
    assert sum(r.is_visible() for r in rows.all()) == 3
    assert not errors, errors
    page.close()


def test_gallery_in_a_browser(browser, report):
    page, errors = open_page(browser, report[1])
    assert_images_decoded(page)
    img = page.locator("figure.flip img").first
    before = img.get_attribute("src")
    img.hover()
    assert img.get_attribute("src") != before  # hover peeks at Mitsuba's sphere
    assert not errors, errors
    page.close()


def test_report_screenshot_for_the_readme(browser, report):
    """Keeps docs/report-row.png current when PHONGREF_SCREENSHOT is set."""
    target = os.environ.get("PHONGREF_SCREENSHOT")
    if not target:
        pytest.skip("set PHONGREF_SCREENSHOT=docs/report-row.png to refresh the README screenshot")
    page, _ = open_page(browser, report[0])
    page.set_viewport_size({"width": 1300, "height": 900})
    page.locator("section.row[data-name=phong]").screenshot(path=target)
    page.close()


HOSTILE_DESCRIPTION = '<img src=x onerror="window.__pwned = 1"> & </textarea><script>window.__pwned = 2</script>'
HOSTILE_MATERIAL = 'a.b</pre><script>window.__pwned = 3</script>'


def test_hostile_user_scene_is_shown_as_text(browser, tmp_path):
    """A user's scene (mixed with a setup) with markup in its description, material and file name."""
    import json

    text = f"""description = {json.dumps(HOSTILE_DESCRIPTION)}
[render]
width = 40
height = 30
spp = 4
[camera]
origin = [0.0, 0.0, 5.0]
target = [0.0, 0.0, 0.0]
up = [0.0, 1.0, 0.0]
[[lights]]
type = "directional"
direction = [1.0, -1.0, -1.0]
intensity = [1.0, 1.0, 1.0]
[materials.{json.dumps(HOSTILE_MATERIAL)}]
kd = 0.7
[[objects]]
type = "sphere"
center = [0.0, 0.0, 0.0]
radius = 1.0
material = {json.dumps(HOSTILE_MATERIAL)}
"""
    scene_file = tmp_path / '"><svg onload=alert(1)>.toml'
    scene_file.write_text(text)
    out = tmp_path / "report"
    page_path, passed = build_report(out, [str(scene_file), "emissive"], galleries=False)
    assert passed
    page, errors = open_page(browser, page_path)
    assert_images_decoded(page)
    assert page.evaluate("typeof window.__pwned") == "undefined"
    assert page.locator("script").count() == 1  # only the page's own
    body = page.locator("body").text_content()  # the scene's TOML is in a closed <details>
    assert HOSTILE_DESCRIPTION in body and HOSTILE_MATERIAL in body
    assert page.locator("section.row").count() == 2
    assert not errors, errors
    page.close()
