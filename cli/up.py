"""``scancloud up``: every process on loopback, a streamed survey, a summary."""

from __future__ import annotations

import signal
import subprocess
import sys
import time
from datetime import UTC, datetime
from pathlib import Path

from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

from clients.local_service import LocalService
from clients.rest import ApiError, ScanCloudClient
from scancloud.scene import default_scene
from workers.simulator import SimulatorSettings, plan

READY_TIMEOUT_S = 60.0


def spawn(args: list[str]) -> subprocess.Popen:
    """Start ``scancloud <args>`` as a child process of this Python."""
    return subprocess.Popen([sys.executable, "-m", "cli.main", *args])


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
) -> None:
    url = f"http://127.0.0.1:{port}"
    zenoh_ep = f"tcp/127.0.0.1:{zenoh_port}"
    survey = survey or "demo-" + datetime.now(UTC).strftime("%Y%m%d-%H%M%S")
    settings = SimulatorSettings(survey=survey, medium=medium, rate_traces_per_s=rate)
    scene = default_scene(medium)
    total = len(plan(settings, scene))
    console.print(
        f"[bold]ScanCloud[/bold]: service on {url}, Zenoh on {zenoh_ep}, data in {data_dir}/"
    )
    service = LocalService(data_dir, port=port, zenoh_port=zenoh_port).start()
    cart = None
    try:
        service.wait_ready(READY_TIMEOUT_S)
        with ScanCloudClient(url) as api:
            cart = spawn(
                [
                    "simulate",
                    "--survey",
                    survey,
                    "--medium",
                    medium,
                    "--rate",
                    str(rate),
                    "--url",
                    url,
                    "--zenoh-connect",
                    zenoh_ep,
                ]
            )
            traces = _follow(console, api, survey, cart, total)
            stats = api.stats(survey)
            strongest = api.query(
                f"SELECT median(depth_m), count(*) FROM (SELECT depth_m FROM points "
                f"WHERE survey_id = '{survey}' ORDER BY amplitude DESC LIMIT 50)"
            ).rows[0]
        truth = scene.objects[0] if scene.objects else None
        _summary(console, url, survey, traces, total, stats, strongest, truth)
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
        service.stop()


def _follow(
    console: Console, api: ScanCloudClient, survey: str, cart: subprocess.Popen, total: int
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
            if cart.poll() is not None and (traces >= total or cart.returncode):
                return traces
            time.sleep(0.25)


def _summary(
    console: Console, url: str, survey: str, traces: int, total: int, stats, strongest, truth
) -> None:
    console.print(f"\n[bold green]survey {survey} done[/bold green]")
    console.print(f"  A-scans ingested : {traces:,} of {total:,} sent")
    console.print(f"  ScanCloud points : {stats.points:,} in {stats.segments} raw segments")
    if strongest[0] is not None and truth is not None:
        top = truth.centre_m[2] - truth.radius_m
        console.print(
            f"  strongest points : median depth {strongest[0]:.3f} m "
            f"(buried {type(truth).__name__.lower()} top at {top:.3f} m)"
        )
    console.print(f"  REST API         : {url}/docs")
    console.print(f"  points           : {url}/v1/surveys/{survey}/points?limit=10")
    console.print(f"  B-scan           : {url}/v1/surveys/{survey}/carts/cart-1/bscan?format=png")
    console.print(f"  metrics          : {url}/metrics")
    console.print(
        f'  SQL              : scancloud sql "SELECT cart, count(*) FROM v_points '
        f"WHERE survey_id = '{survey}' GROUP BY cart\""
    )
