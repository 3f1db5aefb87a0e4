"""phongref's Mitsuba integrators, one per file."""
