"""Frame file formats: native JSON Lines, CSV export, CAD-60 import."""
