"""``scancloud up``: every process on loopback, a streamed survey, a summary.

The processes: the service (:class:`clients.local_service.LocalService`), the simulated cart
(``scancloud simulate``) and the RoI / classification worker (``scancloud roi-worker``, its log
in ``<data_dir>/roi-worker.log``), all stopped with SIGINT when ``up`` ends.
"""

from __future__ import annotations

import signal
import subprocess
import sys
import time
from datetime import UTC, datetime
from pathlib import Path
from typing import IO

from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

import scancloud
from clients.local_service import LocalPolicyServer, LocalService
from clients.rest import ApiError, ScanCloudClient
from scancloud.scene import default_scene
from schemas.api import AnalysisPublic
from workers.roi_worker import TRAIN_COMMAND, RoiWorkerSettings
from workers.simulator import SimulatorSettings, plan

READY_TIMEOUT_S = 60.0
POLICY_CHECKPOINT = Path(scancloud.__file__).parent / "data" / "policy.pt"
ADAPTIVE_EVERY_POINTS = 500  # the worker's I for the adaptive cart: about 10 moves
ANALYSIS_WAIT_S = 60.0  # after the survey, for the RoI worker's last analysis


def spawn(args: list[str], log: IO[bytes] | None = None) -> subprocess.Popen:
    """Start ``scancloud <args>`` as a child process of this Python (output to ``log``)."""
    return subprocess.Popen(
        [sys.executable, "-m", "cli.main", *args],
        stdout=log,
        stderr=None if log is None else subprocess.STDOUT,
    )


def start_roi_worker(
    console: Console, url: str, survey: str, log_path: Path, every_points: int | None = None
) -> tuple[subprocess.Popen | None, IO[bytes] | None]:
    """The RoI worker on the survey, or None (with a warning) without a classifier."""
    checkpoint = RoiWorkerSettings().checkpoint
    if not checkpoint.is_file():
        console.print(
            f"[yellow]RoI worker not started: no classifier checkpoint at {checkpoint} "
            f"(make it with `{TRAIN_COMMAND}`)[/yellow]",
            soft_wrap=True,
        )
        return None, None
    log = log_path.open("ab")
    extra = [] if every_points is None else ["--every-points", str(every_points), "--every-s", "1"]
    proc = spawn(["roi-worker", "--url", url, "--survey", survey, *extra], log)
    return proc, log


def start_policy(console: Console, port: int, log_path: Path) -> LocalPolicyServer | None:
    """The policy server on the shipped actor, ready; None (with a warning) without one."""
    if not POLICY_CHECKPOINT.is_file():
        console.print(
            f"[yellow]no actor checkpoint at {POLICY_CHECKPOINT} (make it with `scancloud "
            "train`): the cart runs the lawnmower instead[/yellow]",
            soft_wrap=True,
        )
        return None
    server = LocalPolicyServer(POLICY_CHECKPOINT, log_path, port=port).start()
    server.wait_ready(READY_TIMEOUT_S)
    return server


def wait_analysed(
    api: ScanCloudClient, survey: str, worker: subprocess.Popen, timeout_s: float
) -> list[AnalysisPublic]:
    """Wait until the worker analysed the survey's last point; its analyses, oldest first."""
    deadline = time.monotonic() + timeout_s
    last_point = api.stats(survey).last_point_id or 0
    while worker.poll() is None and time.monotonic() < deadline:
        latest = api.latest_analysis(survey)
        if latest is not None and latest.last_point_id >= last_point:
            break
        time.sleep(0.25)
    items: list[AnalysisPublic] = []
    after = 0
    while True:
        page = api.analyses(survey, after_id=after, limit=1000)
        items.extend(page.items)
        if page.next_cursor is None:
            return items
        after = page.next_cursor


def stop(proc: subprocess.Popen, timeout_s: float = 30.0) -> None:
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout_s)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def run_up(
    console: Console,
    *,
    once: bool,
    port: int,
    zenoh_port: int,
    data_dir: Path,
    survey: str | None,
    medium: str,
    rate: float,
    lawnmower: bool = False,
    policy_port: int = 8100,
) -> None:
    url = f"http://127.0.0.1:{port}"
    zenoh_ep = f"tcp/127.0.0.1:{zenoh_port}"
    survey = survey or "demo-" + datetime.now(UTC).strftime("%Y%m%d-%H%M%S")
    settings = SimulatorSettings(survey=survey, medium=medium, rate_traces_per_s=rate)
    scene = default_scene(medium)
    console.print(
        f"[bold]ScanCloud[/bold]: service on {url}, Zenoh on {zenoh_ep}, data in {data_dir}/"
    )
    console.print(
        "[bold yellow]dev mode[/bold yellow]: no token is asked (loopback only); "
        "`scancloud serve` with tokens outside a laptop (docs/security.md)"
    )
    service = LocalService(data_dir, port=port, zenoh_port=zenoh_port).start()
    cart = worker = worker_log = None
    policy: LocalPolicyServer | None = None
    worker_log_path = data_dir / "roi-worker.log"
    moves_path = data_dir / f"{survey}-moves.json"
    analyses: list[AnalysisPublic] | None = None
    try:
        service.wait_ready(READY_TIMEOUT_S)
        console.print(f"watch it live: {url}/viewer?survey={survey}")
        if not lawnmower:
            policy = start_policy(console, policy_port, data_dir / "policy.log")
        adaptive = policy is not None
        worker, worker_log = start_roi_worker(
            console, url, survey, worker_log_path, ADAPTIVE_EVERY_POINTS if adaptive else None
        )
        common = ["--survey", survey, "--medium", medium, "--url", url, "--zenoh-connect", zenoh_ep]
        if adaptive:
            console.print(f"adaptive cart: every move from the policy server on {policy.url}")
            args = ["cart", *common, "--policy-url", policy.url, "--report", str(moves_path)]
            total = None
        else:
            args = ["simulate", *common, "--rate", str(rate)]
            total = len(plan(settings, scene))
        with ScanCloudClient(url) as api:
            cart = spawn(args)
            traces = _follow(console, api, survey, cart, total)
            if worker is not None:
                with console.status("RoI worker: analysing the last points ..."):
                    analyses = wait_analysed(
                        api, survey, worker, RoiWorkerSettings().every_s + ANALYSIS_WAIT_S
                    )
            stats = api.stats(survey)
            strongest = api.query(
                f"SELECT median(depth_m), count(*) FROM (SELECT depth_m FROM points "
                f"WHERE survey_id = '{survey}' ORDER BY amplitude DESC LIMIT 50)"
            ).rows[0]
        truth = scene.objects[0] if scene.objects else None
        _summary(console, url, survey, traces, total, stats, strongest, truth)
        if adaptive:
            _moves_summary(console, moves_path)
        _analysis_summary(console, worker, analyses, worker_log_path)
        if cart.returncode:
            raise RuntimeError(f"the simulated cart exited with code {cart.returncode}")
        if not once:
            console.print("serving; press Ctrl-C to stop")
            service.proc.wait()
    except KeyboardInterrupt:
        console.print("stopping")
    finally:
        if cart is not None:
            stop(cart)
        if worker is not None:
            stop(worker)
        if worker_log is not None:
            worker_log.close()
        if policy is not None:
            policy.stop()
        service.stop()


def _moves_summary(console: Console, path: Path) -> None:
    """How the adaptive cart went: moves, A-scans, why it stopped, which model chose."""
    import json

    if not path.is_file():
        console.print(f"  adaptive cart    : [red]no report at {path}[/red]")
        return
    r = json.loads(path.read_text())
    versions = sorted({m["model_version"] for m in r["moves"]})
    console.print(
        f"  adaptive cart    : {len(r['moves'])} moves chosen by the policy server (model "
        f"{', '.join(versions)}), {r['ascans']:,} A-scans, {r['distance_m']:.1f} m, battery "
        f"{r['battery']:.2f}, stopped on {r['stop_reason']}; moves in {path}",
        soft_wrap=True,
    )


def _follow(
    console: Console, api: ScanCloudClient, survey: str, cart: subprocess.Popen, total: int | None
) -> int:
    """Progress bar of stored A-scans until the cart is done and everything is stored."""
    columns = (
        TextColumn("{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("A-scans"),
        TimeElapsedColumn(),
        TextColumn("{task.fields[points]} points"),
    )
    with Progress(*columns, console=console) as progress:
        task = progress.add_task(f"survey {survey}", total=total, points=0)
        traces = 0
        while True:
            try:
                stats = api.stats(survey)
                traces = stats.traces
                progress.update(task, completed=traces, points=f"{stats.points:,}")
            except ApiError:  # the cart has not created the survey yet
                pass
            if cart.poll() is not None and (total is None or traces >= total or cart.returncode):
                return traces
            time.sleep(0.25)


def _summary(
    console: Console,
    url: str,
    survey: str,
    traces: int,
    total: int | None,
    stats,
    strongest,
    truth,
) -> None:
    console.print(f"\n[bold green]survey {survey} done[/bold green]")
    sent = "" if total is None else f" of {total:,} sent"
    console.print(f"  A-scans ingested : {traces:,}{sent}")
    console.print(f"  ScanCloud points : {stats.points:,} in {stats.segments} raw segments")
    if strongest[0] is not None and truth is not None:
        top = truth.centre_m[2] - truth.radius_m
        console.print(
            f"  strongest points : median depth {strongest[0]:.3f} m "
            f"(buried {type(truth).__name__.lower()} top at {top:.3f} m)"
        )
    console.print(f"  live viewer      : {url}/viewer?survey={survey}")
    console.print(f"  REST API         : {url}/docs")
    console.print(f"  points           : {url}/v1/surveys/{survey}/points?limit=10")
    console.print(f"  B-scan           : {url}/v1/surveys/{survey}/carts/cart-1/bscan?format=png")
    console.print(f"  metrics          : {url}/metrics")
    console.print(
        f'  SQL              : scancloud sql "SELECT cart, count(*) FROM v_points '
        f"WHERE survey_id = '{survey}' GROUP BY cart\""
    )


def _analysis_summary(
    console: Console,
    worker: subprocess.Popen | None,
    analyses: list[AnalysisPublic] | None,
    log_path: Path,
) -> None:
    """The RoI worker's result: how many analyses, and what the latest one found."""
    if worker is None:
        return
    if worker.poll() is not None:
        console.print(
            f"  RoI worker       : [red]exited with code {worker.returncode}[/red] "
            f"(log {log_path})",
            soft_wrap=True,
        )
    if not analyses:
        console.print(f"  RoI analyses     : none yet (log {log_path})", soft_wrap=True)
        return
    a = analyses[-1]
    props = a.properties or {}
    found = f"{a.label} (r_sc {a.r_sc or 0.0:.3f})"
    if props.get("material"):
        found += f", material {props['material']}"
    if props.get("depth_m") is not None:
        found += f", top at {props['depth_m']:.3f} m"
    console.print(
        f"  RoI analyses     : {len(analyses)}, the latest over {a.n_points:,} points: {found}"
    )
    if a.roi_box is not None:
        b = a.roi_box
        console.print(
            f"  RoI              : x {b.x_min:.2f}..{b.x_max:.2f} m, y {b.y_min:.2f}..{b.y_max:.2f}"
            f" m, depth {b.depth_min:.2f}..{b.depth_max:.2f} m, {a.roi_n_points:,} points, "
            f"volume {a.volume_m3 or 0.0:.4f} m3 (r_roi {a.r_roi or 0.0:.3f}); log {log_path}",
            soft_wrap=True,
        )
