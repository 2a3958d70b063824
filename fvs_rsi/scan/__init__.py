"""Viewpoint scanning (the paper's section III.B): from which camera distances and angles is the
hole identified, and how reliably? See docs/scan.md."""
