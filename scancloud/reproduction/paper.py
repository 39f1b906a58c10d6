"""The paper's published figures (Sec. V), keyed by our medium names.

Only Tables II and III print numbers; Figs. 5 and 6 are plots without values, so the
reproduction compares their trends (detection falling with bulk density and water; accuracy
rising with the grid side) rather than numbers.
"""

from __future__ import annotations

MEDIA = ("dry_sand", "wet_sand", "pavement", "peplinski_soil")
"""Our media in the paper's column order (dry sand, wet sand, pavement, heterogeneous soil)."""

MEDIUM_TITLES = {
    "dry_sand": "dry sand",
    "wet_sand": "wet sand",
    "pavement": "pavement",
    "peplinski_soil": "heterogeneous soil",
}

TABLE_II = {
    "amplitude": (85.1, 83.5, 84.2, 82.8),
    "classification": (90.1, 87.9, 89.1, 83.0),
    "roi": (90.7, 88.4, 89.5, 87.4),
    "combined": (91.3, 89.1, 90.6, 88.0),
}
"""Table II: classification accuracy, %, per reward choice, in :data:`MEDIA` order."""

TABLE_III = {
    3: (3.25e3, 4.32e3, 4.12e3, 4.25e3),
    4: (3.02e3, 4.25e3, 4.05e3, 4.21e3),
    5: (3.11e3, 4.16e3, 3.84e3, 4.03e3),
    8: (2.61e3, 3.64e3, 3.21e3, 3.56e3),
    11: (2.95e3, 3.98e3, 3.56e3, 3.95e3),
}
"""Table III: time steps to convergence per grid side ``m``, in :data:`MEDIA` order."""
