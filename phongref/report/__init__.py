"""HTML pages: the comparison report, the sphere galleries, and how pages are published.

:mod:`~phongref.report.report` (``phongref report``),
:mod:`~phongref.report.gallery` (Foley's sphere figures),
:mod:`~phongref.report.publish` (atomic pages, run folders, Jinja2 templates
in ``templates/``).
"""

from phongref.report.report import build_report, write_gallery, write_problems

__all__ = ["build_report", "write_gallery", "write_problems"]
