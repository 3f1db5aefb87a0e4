"""The scene-format documentation keeps up with the parser."""

import re
from pathlib import Path

import pytest

from phongref import parse_scene

DOC = Path(__file__).resolve().parents[1] / "docs" / "scene-format.md"

KEYS = {
    "": ["description", "ambient"],
    "render": ["width", "height", "spp", "background", "shadows"],
    "camera": ["origin", "target", "up", "fov"],
    "lights": ["type", "position", "intensity", "attenuation", "direction"],
    "depth_cue": ["colour", "near", "far", "s_near", "s_far"],
    "materials": ["ki", "ka", "kd", "ks", "n", "Od", "Os", "lobe"],
    "objects": ["type", "center", "radius", "material", "transform", "scale", "rotate", "angle", "translate",
                "shading", "generate", "file"],
}


@pytest.mark.parametrize("table, key", [(t, k) for t, ks in KEYS.items() for k in ks])
def test_every_key_has_an_example(table, key):
    assert re.search(rf"(^|[{{\s]){re.escape(key)} = ", DOC.read_text(), re.M), f"{table}.{key} has no example"


def test_the_documented_example_scene_loads():
    """The doc's blocks, minus the alternative attenuation lines, form one valid scene."""
    from phongref.scene import tomllib  # tomli on Python 3.10

    blocks = re.findall(r"```toml\n(.*?)```", DOC.read_text(), re.S)
    text = "\n".join(blocks)
    # The attenuation block lists alternatives for one key: keep the first form.
    text = re.sub(r'^attenuation = "inverse_square"\n^attenuation = \[1.0, 0.05, 0.02\]\n', "", text, flags=re.M)
    data = tomllib.loads(text)
    scene = parse_scene(data, str(DOC))
    assert scene.materials and scene.objects and scene.lights and scene.depth_cue
