"""POV-Ray 3.7 as a third renderer: export a scene exactly (or refuse), render it, read it back.

:mod:`~phongref.povray.export` writes the scene description language and says
what POV-Ray cannot express exactly; :mod:`~phongref.povray.render` runs
``povray`` in a temporary directory and reads its half-float OpenEXR back as
linear float32. The comparison with the native renderer is
:mod:`phongref.compare.povray`; docs/design.md, "POV-Ray", has the mapping and
its measurements.
"""

from phongref.povray.export import POV_VERSION, Refusal, check_exportable, refusals, scene_to_pov, write_pov
from phongref.povray.render import (
    find_povray,
    povray_version,
    render_povray,
    render_povray_samples,
    require_povray,
)

__all__ = ["POV_VERSION", "Refusal", "check_exportable", "refusals", "scene_to_pov", "write_pov",
           "find_povray", "povray_version", "render_povray", "render_povray_samples", "require_povray"]
