"""``scancloud validate-sim``: the fast engine against gprMax, as a table and a PNG."""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np
from PIL import Image
from rich.console import Console
from rich.table import Table

from scancloud.sim_validation import (
    SHARED_TOLERANCE,
    Tolerance,
    compare_case,
    compare_shared,
    gprmax_cases,
)
from scancloud.validation import Bscan, BscanComparison, envelope_image, resample_envelope


def _panel(bscan: Bscan, on: Bscan, height: int = 300) -> np.ndarray:
    """Envelope image of a background-removed B-scan on ``on``'s time axis, time downwards."""
    env = resample_envelope(envelope_image(bscan), bscan.dt_ns, bscan.delay_ns, on.time_ns)
    img = (255 * np.clip(env / (env.max() or 1.0), 0, 1)).astype(np.uint8).T
    return np.asarray(Image.fromarray(img).resize((img.shape[1] * 4, height)))


def _row(name: str, c: BscanComparison, tol: Tolerance, extra: str = "") -> list[str]:
    ok = c.passes(tol.apex_rel, tol.peak_rel, tol.min_correlation)
    peak = f"{100 * c.peak_rel_err_max:.2f} %" + ("" if tol.peak_rel < 1 else " (info)")
    return [
        name,
        f"{c.apex_time_ref_ns:.4f}",
        f"{c.apex_time_cand_ns:.4f}",
        f"{100 * c.apex_rel_err:.2f} %",
        peak,
        f"{c.correlation:.4f}",
        "[green]pass[/green]" if ok else "[red]FAIL[/red]",
        extra,
    ]


def run_validation(console: Console, shared_dir: Path, out_png: Path, gprmax: bool = True) -> bool:
    """Print the validation table, write the side-by-side PNG; True when every case passes."""
    table = Table(title="fast engine vs gprMax (2-D, background removed, delays removed)")
    for col in (
        "scene",
        "apex gprMax ns",
        "apex fast ns",
        "apex err",
        "peak err max",
        "env. corr.",
        "result",
        "gprMax s/trace",
    ):
        table.add_column(col)
    results, panels = [], []
    c, ref, cand = compare_shared(shared_dir)
    results.append(
        c.passes(
            SHARED_TOLERANCE.apex_rel, SHARED_TOLERANCE.peak_rel, SHARED_TOLERANCE.min_correlation
        )
    )
    table.add_row(*_row("shared PEC cylinder", c, SHARED_TOLERANCE))
    panels.append((ref, cand))
    if gprmax:
        for case in gprmax_cases():
            with tempfile.TemporaryDirectory() as tmp:
                c, ref, cand, spt = compare_case(case, Path(tmp))
            tol = case.tolerance
            results.append(c.passes(tol.apex_rel, tol.peak_rel, tol.min_correlation))
            table.add_row(*_row(case.name, c, tol, f"{spt:.3f}"))
            panels.append((ref, cand))
    console.print(table)
    console.print(
        f"tolerances: shared apex {SHARED_TOLERANCE.apex_rel:.0%}, per-trace peaks "
        f"{SHARED_TOLERANCE.peak_rel:.0%}, correlation >= {SHARED_TOLERANCE.min_correlation}; "
        "gprMax scenes apex 3 %, correlation >= 0.9"
    )
    rows = [
        np.hstack([_panel(r, r), np.full((300, 8), 255, np.uint8), _panel(f, r)]) for r, f in panels
    ]
    width = max(r.shape[1] for r in rows)
    rows = [np.pad(r, ((0, 8), (0, width - r.shape[1])), constant_values=255) for r in rows]
    out_png.parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray(np.vstack(rows)).save(out_png)
    console.print(f"side-by-side envelopes (gprMax left, fast right): {out_png}")
    return all(results)
