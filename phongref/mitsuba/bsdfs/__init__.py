"""phongref's Mitsuba BSDFs, one per file."""
