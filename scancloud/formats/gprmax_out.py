"""gprMax output files (``.out`` of gprMax 3, ``.h5`` of gprMax 4), read with h5py.

One model run writes one A-scan per receiver, ``rxs/rx<N>/<component>`` of shape
``(Iterations,)``; gprMax's ``outputfiles_merge`` tool gathers the runs of a B-scan into one
file whose datasets are ``(Iterations, n_traces)``, with the antenna positions of every run in
``trace_metadata/srcs/src1/Position`` and ``trace_metadata/rxs/rx<N>/Position`` (gprMax 4).
h5py is a dependency of scancloud, imported when a gprMax file is read.
"""

from __future__ import annotations

from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np

from scancloud.formats.recording import (
    Recording,
    RecordingFormat,
    RecordingFormatError,
    antenna_freq,
    import_reader,
    make_recording,
)

"""How to install what this reader needs."""

COMPONENTS = ("Ex", "Ey", "Ez", "Hx", "Hy", "Hz", "Ix", "Iy", "Iz")
"""Receiver outputs that are real time-domain traces."""

NS_PER_S = 1e9


def read_gprmax(
    path: str | Path,
    *,
    component: str = "Ez",
    rx: int = 1,
    trace_spacing_m: float | None = None,
    antenna_freq_hz: float | None = None,
) -> Recording:
    """Read a gprMax output file, one A-scan or a merged B-scan.

    Parameters
    ----------
    path : str or pathlib.Path
        The ``.out`` / ``.h5`` file (``*_merged.*`` for a B-scan).
    component : str
        Receiver output, one of :data:`COMPONENTS`.
    rx : int
        Receiver number (``rxs/rx<rx>``), from 1.
    trace_spacing_m : float or None
        Trace spacing, m; else the median distance between the antenna positions of
        consecutive traces when the file holds positions.
    antenna_freq_hz : float or None
        Antenna centre frequency, Hz, overriding the source waveform's ``WaveformFrequency``
        (gprMax 4 single runs; for a merged file, that of its first run when that file is
        still beside it; else the default).

    Returns
    -------
    Recording
        ``traces`` float32 (n_traces, Iterations) in the component's unit (V/m, A/m, A);
        ``dt_ns`` from the dataset's ``SampleInterval`` or the file's ``dt`` (s);
        ``time_zero_sample = -TimeSampleOffset / dt`` (0 for E, 0.5 for H without the
        attribute): time zero is the start of the simulation, when the source waveform
        starts (the Ricker peak comes ``sqrt(2) / f`` later, see
        :func:`scancloud.wavelet.ricker_delay_ns`). Positions are the transmitter-receiver
        midpoints, gprMax ``(X, Z)`` as our ``(x_m, y_m)`` (gprMax ``Y`` is up), from the merged
        file's ``trace_metadata``, else from ``srcs/src1`` and ``rxs/rx<rx>`` ``Position`` and
        the ``srcsteps`` / ``rxsteps`` (cells) of the file; None when the file holds neither.
        ``antenna_offset_m`` is the mean transmitter-receiver distance; ``bits`` the
        dataset's float width.

    Raises
    ------
    ImportError
        When h5py is not installed.
    RecordingFormatError
        When the file is not HDF5, has no ``gprMax`` attribute, lacks the receiver or the
        component, or its sample interval.
    """
    h5py = import_reader("h5py", "gprMax output")
    path = Path(path)
    if not path.is_file():
        raise RecordingFormatError(f"{path}: cannot read the gprMax output: no such file")
    if not h5py.is_hdf5(str(path)):
        raise RecordingFormatError(f"{path}: not an HDF5 file, so not a gprMax output")
    if component not in COMPONENTS:
        raise RecordingFormatError(f"{path}: component {component!r} is not one of {COMPONENTS}")
    with h5py.File(path, "r") as f:
        if "gprMax" not in f.attrs:
            raise RecordingFormatError(f"{path}: HDF5 without a gprMax attribute: not gprMax")
        rx_path = f"rxs/rx{rx}"
        if rx_path not in f:
            found = ", ".join(sorted(f["rxs"])) if "rxs" in f else "none"
            raise RecordingFormatError(f"{path}: no receiver {rx_path} (receivers: {found})")
        if component not in f[rx_path]:
            found = ", ".join(sorted(f[rx_path]))
            raise RecordingFormatError(f"{path}: {rx_path} has no {component} (it has {found})")
        ds = f[f"{rx_path}/{component}"]
        values = np.asarray(ds)
        if values.ndim not in (1, 2) or values.shape[0] == 0:
            raise RecordingFormatError(f"{path}: {ds.name} has shape {values.shape}, not a trace")
        iterations = f.attrs.get("Iterations")
        if iterations is not None and values.shape[0] != int(iterations):
            raise RecordingFormatError(
                f"{path}: {ds.name} has {values.shape[0]} samples, the file says {iterations}"
            )
        dt_s = ds.attrs.get("SampleInterval", f.attrs.get("dt"))
        if dt_s is None:
            raise RecordingFormatError(f"{path}: no sample interval (attribute dt)")
        dt_s = float(dt_s)
        fallback = -0.5 * dt_s if component[0] in "HI" else 0.0
        offset_s = float(ds.attrs.get("TimeSampleOffset", fallback))
        traces = np.ascontiguousarray(np.atleast_2d(values.T), dtype=np.float32)
        tx, rxp, source = _positions(f, rx_path, traces.shape[0])
        freq = _waveform_freq_hz(h5py, f, path)
        header: dict[str, Any] = {k: _plain(v) for k, v in f.attrs.items()}
        header |= {"file": str(path), "component": component, "rx": rx, "positions_from": source}
        bits = 8 * ds.dtype.itemsize

    spacing, x_m, y_m, offset_m = trace_spacing_m, None, None, 0.0
    if tx is not None and rxp is not None:
        mid = (tx + rxp) / 2.0
        x_m, y_m = np.ascontiguousarray(mid[:, 0]), np.ascontiguousarray(mid[:, 2])
        offset_m = float(np.mean(np.linalg.norm(rxp - tx, axis=1)))
        steps = np.hypot(np.diff(x_m), np.diff(y_m))
        if spacing is None and steps.size and np.median(steps) > 0:
            spacing = float(np.median(steps))
    dt_ns = dt_s * NS_PER_S
    return make_recording(
        path,
        traces=traces,
        dt_ns=dt_ns,
        time_zero_sample=0.0 - offset_s / dt_s,
        antenna_freq_hz=antenna_freq(freq, antenna_freq_hz, header),
        antenna_offset_m=offset_m,
        trace_spacing_m=spacing,
        x_m=x_m,
        y_m=y_m,
        bits=bits,
        range_ns=traces.shape[1] * dt_ns,
        format=RecordingFormat.GPRMAX,
        header=header,
    )


def _positions(f: Any, rx_path: str, n: int) -> tuple[np.ndarray | None, np.ndarray | None, str]:
    """Transmitter and receiver positions (n, 3) in gprMax axes, m, and where they came from."""
    meta_tx, meta_rx = "trace_metadata/srcs/src1/Position", f"trace_metadata/{rx_path}/Position"
    if meta_tx in f and meta_rx in f:
        tx = np.asarray(f[meta_tx], dtype=np.float64)
        rx = np.asarray(f[meta_rx], dtype=np.float64)
        if tx.shape == rx.shape == (n, 3):
            return tx, rx, "trace_metadata"
    src = f.get("srcs/src1")
    if src is None or "Position" not in src.attrs or "Position" not in f[rx_path].attrs:
        return None, None, "none"
    k = np.arange(n, dtype=np.float64)[:, None]
    cell = np.asarray(f.attrs.get("dx_dy_dz", np.zeros(3)), dtype=np.float64)
    src_step = np.asarray(f.attrs.get("srcsteps", np.zeros(3)), dtype=np.float64) * cell
    rx_step = np.asarray(f.attrs.get("rxsteps", np.zeros(3)), dtype=np.float64) * cell
    tx = np.asarray(src.attrs["Position"], dtype=np.float64) + k * src_step
    rx = np.asarray(f[rx_path].attrs["Position"], dtype=np.float64) + k * rx_step
    return tx, rx, "position and steps"


def _waveform_freq_hz(h5py: ModuleType, f: Any, path: Path) -> float | None:
    """Centre frequency of the source waveform of the file, or of its first merged run, Hz."""
    excitation = f.get("srcs/src1/excitation")
    if excitation is not None and "WaveformFrequency" in excitation.attrs:
        return float(excitation.attrs["WaveformFrequency"])
    names = f.get("trace_metadata/InputFiles")
    if names is None or names.shape[0] == 0:
        return None
    first = path.parent / str(_plain(names[0]))
    if first == path or not first.is_file() or not h5py.is_hdf5(str(first)):
        return None
    with h5py.File(first, "r") as run:
        excitation = run.get("srcs/src1/excitation")
        if excitation is None or "WaveformFrequency" not in excitation.attrs:
            return None
        return float(excitation.attrs["WaveformFrequency"])


def _plain(value: Any) -> Any:
    """An HDF5 attribute as a plain Python value (lists for arrays, str for bytes)."""
    if isinstance(value, bytes):
        return value.decode("utf-8", "replace")
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    return value
