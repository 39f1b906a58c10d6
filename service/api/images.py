"""PNG rendering of radargrams."""

from __future__ import annotations

import io

import numpy as np
from PIL import Image


def bscan_png(traces: np.ndarray, clip_percentile: float = 99.0) -> bytes:
    """Grey-scale PNG of a B-scan: traces left to right, time downwards, 0 amplitude grey.

    Parameters
    ----------
    traces : numpy.ndarray
        float (n_traces, n_samples).
    clip_percentile : float
        Amplitudes beyond this percentile of ``|traces|`` saturate.
    """
    x = np.asarray(traces, dtype=np.float32).T
    scale = float(np.percentile(np.abs(x), clip_percentile)) or 1.0
    grey = np.clip(127.5 + 127.5 * x / scale, 0, 255).astype(np.uint8)
    buf = io.BytesIO()
    Image.fromarray(grey, mode="L").save(buf, format="PNG")
    return buf.getvalue()
