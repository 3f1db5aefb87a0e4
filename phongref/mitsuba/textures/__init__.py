"""phongref's Mitsuba textures, one per file."""
