"""The ``scancloud`` command line (typer)."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.console import Console
from rich.table import Table

app = typer.Typer(
    help="ScanCloud: streaming GPR ScanCloud service.",
    no_args_is_help=True,
    pretty_exceptions_show_locals=False,
)
console = Console()

DEFAULT_URL = "http://127.0.0.1:8000"
UrlOpt = Annotated[str, typer.Option(help="base URL of a running service")]
DataOpt = Annotated[Path, typer.Option(help="folder of the DuckDB file and raw/")]


@app.command()
def serve(
    host: Annotated[str, typer.Option()] = "127.0.0.1",
    port: Annotated[int, typer.Option()] = 8000,
    data_dir: DataOpt = Path("data"),
    zenoh_listen: Annotated[
        str, typer.Option(help="comma-separated Zenoh endpoints")
    ] = "tcp/127.0.0.1:7447",
    zenoh_connect: Annotated[str, typer.Option(help="comma-separated Zenoh endpoints")] = "",
    dev: Annotated[
        bool,
        typer.Option("--dev", help="dev mode: ask no token (only on a trusted machine)"),
    ] = False,
) -> None:
    """Run the service: ingest (Zenoh + HTTP), REST API, the DuckDB store.

    Outside dev mode it needs SCANCLOUD_WRITE_TOKEN, SCANCLOUD_SQL_TOKEN and
    SCANCLOUD_ADMIN_TOKEN (and takes SCANCLOUD_READ_TOKEN to close the GET routes).
    """
    from service.auth import InsecureConfigError
    from service.main import main
    from service.settings import ServiceSettings

    given = {"dev_mode": True} if dev else {}
    try:
        main(
            ServiceSettings(
                host=host,
                port=port,
                data_dir=data_dir,
                zenoh_listen=_split(zenoh_listen),
                zenoh_connect=_split(zenoh_connect),
                **given,
            )
        )
    except InsecureConfigError as exc:
        console.print(f"[red]{exc}[/red]", soft_wrap=True)
        raise typer.Exit(2) from None


@app.command()
def simulate(
    survey: Annotated[str, typer.Option()] = "demo",
    cart: Annotated[str, typer.Option()] = "cart-1",
    medium: Annotated[
        str, typer.Option(help="dry_sand | wet_sand | pavement | peplinski_soil")
    ] = "dry_sand",
    rate: Annotated[float, typer.Option(help="A-scans per second")] = 2000.0,
    frame_traces: Annotated[int, typer.Option(help="A-scans per frame")] = 100,
    line_spacing_m: Annotated[float, typer.Option()] = 0.1,
    trace_spacing_m: Annotated[float, typer.Option()] = 0.02,
    stacks: Annotated[int, typer.Option()] = 4,
    seed: Annotated[int, typer.Option()] = 0,
    url: UrlOpt = DEFAULT_URL,
    zenoh_connect: Annotated[str, typer.Option()] = "tcp/127.0.0.1:7447",
    engine: Annotated[
        str, typer.Option(help="fast (ray model) | gprmax (2-D FDTD per line: slow, [gprmax])")
    ] = "fast",
    gprmax_cell_m: Annotated[float, typer.Option(help="FDTD cell of the gprmax engine, m")] = 0.005,
    journal: Annotated[
        Path | None,
        typer.Option(help="journal folder: every frame sent again until stored (exactly once)"),
    ] = None,
    wait_stored_s: Annotated[
        float, typer.Option(help="wait this long at the end until every A-scan is stored")
    ] = 60.0,
) -> None:
    """Run a simulated cart: a lawnmower survey streamed to the service over Zenoh."""
    from rich.progress import Progress

    from workers.simulator import SimulatorSettings, main

    settings = SimulatorSettings(
        survey=survey,
        cart=cart,
        medium=medium,
        rate_traces_per_s=rate,
        frame_traces=frame_traces,
        line_spacing_m=line_spacing_m,
        trace_spacing_m=trace_spacing_m,
        stacks=stacks,
        seed=seed,
        service_url=url,
        zenoh_connect=_split(zenoh_connect),
        engine=engine,
        gprmax_cell_m=gprmax_cell_m,
        journal_dir=journal,
        wait_stored_s=wait_stored_s,
    )
    with Progress(console=console, transient=True) as progress:
        task = progress.add_task(f"cart {cart} -> survey {survey}", total=None)
        report = main(
            settings, lambda sent, total: progress.update(task, completed=sent, total=total)
        )
    console.print(
        f"sent {report.traces_sent} A-scans in {report.frames_sent} frames "
        f"in {report.elapsed_s:.1f} s ({report.traces_sent / max(report.elapsed_s, 1e-9):,.0f}/s)"
    )
    if journal is not None:
        console.print(
            f"journal {journal / cart}: {report.frames_resent} frame(s) sent again, "
            f"{report.traces_unacknowledged} A-scan(s) unacknowledged"
        )
        if report.traces_unacknowledged:
            raise typer.Exit(1)


@app.command()
def cart(
    survey: Annotated[str, typer.Option()] = "adaptive",
    cart: Annotated[str, typer.Option()] = "cart-1",
    medium: Annotated[
        str, typer.Option(help="medium of the default scene (without --scene-seed)")
    ] = "dry_sand",
    scene_seed: Annotated[
        int | None, typer.Option(help="survey the environment's scene of this seed")
    ] = None,
    max_steps: Annotated[int, typer.Option(help="moves before the cart stops")] = 200,
    seed: Annotated[int, typer.Option(help="seed of the start and the receiver noise")] = 0,
    url: UrlOpt = DEFAULT_URL,
    policy_url: Annotated[str, typer.Option(help="policy server")] = "http://127.0.0.1:8100",
    zenoh_connect: Annotated[str, typer.Option()] = "tcp/127.0.0.1:7447",
    report: Annotated[Path | None, typer.Option(help="JSON of every move to write")] = None,
) -> None:
    """Run the adaptive simulated cart: every move asked of the policy server."""
    import dataclasses

    from rich.progress import Progress

    from workers.adaptive_cart import AdaptiveCartSettings, run

    settings = AdaptiveCartSettings(
        survey=survey,
        cart=cart,
        medium=medium,
        scene_seed=scene_seed,
        max_steps=max_steps,
        seed=seed,
        service_url=url,
        policy_url=policy_url,
        zenoh_connect=_split(zenoh_connect),
    )
    with Progress(console=console, transient=True) as progress:
        task = progress.add_task(f"adaptive cart {cart} -> survey {survey}", total=max_steps)
        result = run(settings, lambda mv: progress.update(task, completed=mv.step + 1))
    if report is not None:
        report.write_text(json.dumps(dataclasses.asdict(result), indent=1))
    console.print(
        f"{len(result.moves)} moves, {result.ascans} A-scans, {result.distance_m:.1f} m, "
        f"battery {result.battery:.2f}; stopped on {result.stop_reason}; latest analysis "
        f"{result.label} (r_sc {result.confidence:.2f})"
    )


@app.command()
def policy(
    checkpoint: Annotated[
        Path | None, typer.Option(help="DDPG actor checkpoint (default: the shipped one)")
    ] = None,
    host: Annotated[str, typer.Option()] = "127.0.0.1",
    port: Annotated[int, typer.Option()] = 8100,
    device: Annotated[str, typer.Option(help="cpu | cuda | auto")] = "cpu",
    threads: Annotated[int, typer.Option(help="torch threads")] = 1,
    dev: Annotated[
        bool, typer.Option("--dev", help="dev mode: reload needs no admin token")
    ] = False,
) -> None:
    """Serve the DDPG actor: POST /v1/policy/act, GET /v1/policy, POST /v1/policy/reload
    (the reload needs SCANCLOUD_POLICY_ADMIN_TOKEN outside dev mode)."""
    from cli.policy import DEFAULT_CHECKPOINT, policy_command

    policy_command(checkpoint or DEFAULT_CHECKPOINT, host, port, device, threads, dev)


@app.command("roi-worker")
def roi_worker(
    url: UrlOpt = DEFAULT_URL,
    every_points: Annotated[
        int, typer.Option("--every-points", "-I", help="I: new points that trigger an analysis")
    ] = 2000,
    every_s: Annotated[
        float, typer.Option("--every-s", "-T", help="T: seconds after which any new point does")
    ] = 5.0,
    checkpoint: Annotated[
        Path | None,
        typer.Option(help="classifier checkpoint (default: the shipped scancloud/data/)"),
    ] = None,
    survey: Annotated[
        str, typer.Option(help="comma-separated survey ids to analyse (default: all)")
    ] = "",
    poll_s: Annotated[float, typer.Option(help="pause between two passes, s")] = 0.5,
    once: Annotated[
        bool, typer.Option("--once", help="one pass over surveys with new points, then exit")
    ] = False,
) -> None:
    """Run the RoI / classification worker: every I new points (or T s) per survey, analyse
    the ScanCloud (RoI, signature, CNN) and post the analysis with its rewards."""
    import logging

    import httpx
    from rich.logging import RichHandler

    from clients.rest import ApiError
    from workers.roi_worker import ClassifierMissingError, RoiWorkerSettings, main

    given = {"classifier_path": checkpoint, "surveys": _split(survey) or None}
    settings = RoiWorkerSettings(
        service_url=url,
        every_points=every_points,
        every_s=every_s,
        poll_s=poll_s,
        **{k: v for k, v in given.items() if v is not None},  # else the environment's
    )
    if console.is_terminal:
        logging.basicConfig(
            level=settings.log_level,
            format="%(message)s",
            handlers=[RichHandler(console=console, show_path=False)],
        )
    else:  # a log file (``scancloud up``) or a pipe: one line per record
        logging.basicConfig(
            level=settings.log_level, format="%(asctime)s %(levelname)s %(name)s: %(message)s"
        )
    logging.getLogger("httpx").setLevel(logging.WARNING)  # not a line per request
    try:
        posted = main(settings, once=once)
    except (ClassifierMissingError, ValueError) as exc:  # no checkpoint, or not a usable one
        console.print(f"[red]{exc}[/red]", soft_wrap=True)
        raise typer.Exit(2) from None
    except (ApiError, httpx.TransportError) as exc:  # --once: the service is down or refused
        console.print(f"[red]roi worker: {exc}[/red]", soft_wrap=True)
        raise typer.Exit(1) from None
    console.print(f"roi worker: {posted} analyses posted")


@app.command()
def up(
    once: Annotated[bool, typer.Option("--once", help="stop after the survey")] = False,
    port: Annotated[int, typer.Option()] = 8000,
    zenoh_port: Annotated[int, typer.Option()] = 7447,
    data_dir: DataOpt = Path("data"),
    survey: Annotated[str | None, typer.Option(help="survey id (default: a new one)")] = None,
    medium: Annotated[str, typer.Option()] = "dry_sand",
    rate: Annotated[float, typer.Option(help="A-scans per second of the lawnmower cart")] = 2000.0,
    lawnmower: Annotated[
        bool, typer.Option("--lawnmower", help="the lawnmower cart instead of the adaptive one")
    ] = False,
    policy_port: Annotated[int, typer.Option(help="port of the policy server")] = 8100,
) -> None:
    """Start everything on loopback (service, policy server, adaptive cart, RoI worker),
    survey, summarise."""
    from cli.up import run_up

    run_up(
        console,
        once=once,
        port=port,
        zenoh_port=zenoh_port,
        data_dir=data_dir,
        survey=survey,
        medium=medium,
        rate=rate,
        lawnmower=lawnmower,
        policy_port=policy_port,
    )


@app.command("import")
def import_(
    file: Annotated[Path, typer.Argument(help="DZT, DT1 (+HD), RD3 (+RAD), SEG-Y or gprMax .out")],
    survey: Annotated[str, typer.Option(help="survey id (created if missing)")],
    cart: Annotated[str | None, typer.Option(help="cart id (default: from the file name)")] = None,
    fmt: Annotated[
        str | None,
        typer.Option("--format", help="dzt | dt1 | rd3 | segy | gprmax (default: by name)"),
    ] = None,
    trace_spacing_m: Annotated[
        float | None, typer.Option(help="distance between traces (default: the file's)")
    ] = None,
    velocity_m_per_ns: Annotated[
        float | None, typer.Option(help="wave velocity (default: the file's permittivity)")
    ] = None,
    start_x_m: Annotated[float, typer.Option(help="x of the first trace")] = 0.0,
    start_y_m: Annotated[float, typer.Option(help="y of the first trace")] = 0.0,
    heading_deg: Annotated[float, typer.Option(help="line direction, deg from +x")] = 0.0,
    frame_traces: Annotated[int, typer.Option(help="A-scans per frame")] = 256,
    rate: Annotated[float, typer.Option(help="A-scans per second (0: as fast as stored)")] = 0.0,
    url: UrlOpt = DEFAULT_URL,
    zenoh_connect: Annotated[str, typer.Option()] = "tcp/127.0.0.1:7447",
) -> None:
    """Import a GPR recording: replay it as a cart stream through the Zenoh ingest."""
    from pydantic import ValidationError

    from cli.importing import import_recording
    from clients.rest import ApiError
    from scancloud.formats import RecordingFormatError
    from workers.replay import ReplaySettings

    try:
        settings = ReplaySettings(
            survey=survey,
            cart=cart,
            file_format=fmt,
            trace_spacing_m=trace_spacing_m,
            velocity_m_per_ns=velocity_m_per_ns,
            start_x_m=start_x_m,
            start_y_m=start_y_m,
            heading_deg=heading_deg,
            frame_traces=frame_traces,
            rate_traces_per_s=rate,
            service_url=url,
            zenoh_connect=_split(zenoh_connect),
        )
        report = import_recording(console, file, settings)
    except (
        RecordingFormatError,
        ValidationError,
        ValueError,
        OSError,
        ApiError,
        RuntimeError,
    ) as exc:
        console.print(f"[red]import of {file}: {exc}[/red]", soft_wrap=True)
        raise typer.Exit(2) from None
    if report.traces_stored < report.traces:
        console.print(f"[red]only {report.traces_stored:,} of {report.traces:,} stored[/red]")
        raise typer.Exit(1)


@app.command()
def sql(
    query: Annotated[str, typer.Argument(help="one SELECT statement")],
    url: UrlOpt = DEFAULT_URL,
    data_dir: DataOpt = Path("data"),
    limit: Annotated[int, typer.Option()] = 50,
    as_json: Annotated[bool, typer.Option("--json", help="print JSON instead of a table")] = False,
) -> None:
    """Run read-only SQL: through the running service, or on the file opened read-only."""
    from cli.offline import query_file
    from clients.rest import ApiError, ScanCloudClient

    with ScanCloudClient(url) as api:
        online = api.ready()
        try:
            result = api.query(query, limit=limit) if online else query_file(data_dir, query, limit)
        except ApiError as exc:
            console.print(f"[red]{exc.message}[/red]")
            raise typer.Exit(2) from None
    if as_json:
        typer.echo(json.dumps(result.model_dump(), default=str))
        return
    table = Table(*result.columns, title=None if online else f"(offline: {data_dir})")
    for row in result.rows:
        table.add_row(*(str(v) for v in row))
    console.print(table)
    if result.truncated:
        console.print(f"[yellow]first {limit} rows shown[/yellow]")


@app.command()
def export(
    survey: Annotated[str, typer.Option(help="survey id")],
    out: Annotated[Path, typer.Option(help="output folder")] = Path("export"),
    fmt: Annotated[
        str, typer.Option("--format", help="parquet | las | laz | csv | bscan-png | cscan-png")
    ] = "parquet",
    cart: Annotated[str | None, typer.Option(help="bscan-png: the cart's line")] = None,
    seq_from: Annotated[int | None, typer.Option(help="bscan-png: first A-scan seq")] = None,
    seq_to: Annotated[int | None, typer.Option(help="bscan-png: last A-scan seq")] = None,
    depth_from_m: Annotated[float | None, typer.Option(help="cscan-png: window top, m")] = None,
    depth_to_m: Annotated[float | None, typer.Option(help="cscan-png: window bottom, m")] = None,
    cell_m: Annotated[float | None, typer.Option(help="cscan-png: cell side, m (0.1)")] = None,
    url: UrlOpt = DEFAULT_URL,
    data_dir: DataOpt = Path("data"),
) -> None:
    """Export a survey: Parquet (out/points/survey=<id>/), LAS/LAZ (z = -depth), CSV, PNGs.

    Reads through the service when it runs, else the store file read-only.

    LAS/LAZ/CSV carry roi = 1 for the points in the latest analysis's RoI box.
    """
    from rich.markup import escape

    from cli.exporting import ExportError, ExportOptions, export_survey

    opts = ExportOptions(cart, seq_from, seq_to, depth_from_m, depth_to_m, cell_m)
    try:
        done = export_survey(survey, fmt, out, url, data_dir, opts)
    except ExportError as exc:
        console.print(f"[red]{escape(str(exc))}[/red]", soft_wrap=True)
        raise typer.Exit(2) from None
    where = f" (offline: {data_dir})" if done.offline else ""
    console.print(escape(f"wrote {done.count:,} {done.unit} to {done.path}{where}"))
    if done.note:
        console.print(escape(done.note))


@app.command("validate-sim")
def validate_sim(
    shared: Annotated[Path | None, typer.Option(help="folder of the shared gprMax data")] = None,
    out: Annotated[Path, typer.Option(help="PNG to write")] = Path("validation.png"),
    no_gprmax: Annotated[bool, typer.Option("--no-gprmax", help="only the shared data")] = False,
) -> None:
    """Compare the fast forward engine with gprMax (shared data and scenes run now)."""
    from cli.validate import run_validation
    from scancloud.sim_validation import shared_gprmax_dir

    ok = run_validation(console, shared or shared_gprmax_dir(), out, gprmax=not no_gprmax)
    raise typer.Exit(0 if ok else 1)


def _stack_count(help_text: str) -> Any:
    """A stack-count option: 1 to 65,535 shots a trace (the frame's ``uint16`` field)."""
    return typer.Option(min=1, max=65535, help=help_text)


@app.command("train-classifier")
def train_classifier(
    per_cell: Annotated[int, typer.Option(help="scenes per (medium, shape)")] = 400,
    ms: Annotated[str, typer.Option(help="grid sides to train, comma separated")] = "3,4,5,8,11",
    m: Annotated[int, typer.Option(help="grid side of the saved checkpoint")] = 8,
    epochs: Annotated[int, typer.Option(help="training epochs of the checkpoint's grid side")] = 30,
    sweep_epochs: Annotated[
        int | None, typer.Option(help="epochs of the grid sides other than --m")
    ] = 12,
    members: Annotated[
        int, typer.Option(min=1, help="networks averaged in the checkpoint (the sweep: one)")
    ] = 1,
    workers: Annotated[int, typer.Option(help="processes simulating the clouds")] = 2,
    seed: Annotated[int, typer.Option(help="seed of the data and the training")] = 1,
    data_seeds: Annotated[
        str | None,
        typer.Option(help="seeds of the simulated data, comma separated, one plan each (--seed)"),
    ] = None,
    checkpoint: Annotated[Path, typer.Option(help="checkpoint to write")] = Path(
        "scancloud/data/classifier.pt"
    ),
    report: Annotated[Path, typer.Option(help="Markdown report to write (and .json)")] = Path(
        "docs/results/classifier.md"
    ),
    data: Annotated[Path | None, typer.Option(help="cache of the simulated data (.npz)")] = None,
    medium_weights: Annotated[
        str | None,
        typer.Option(
            help="weights of media in the shape loss, e.g. peplinski_soil=3 (others weigh 1)"
        ),
    ] = None,
    reuse_checkpoint: Annotated[
        bool,
        typer.Option(
            help="evaluate the --checkpoint this same command trained instead of training the "
            "--m side again (the other sides are trained)"
        ),
    ] = False,
    block_share: Annotated[
        float,
        typer.Option(
            min=0.0,
            max=0.7,
            help="share of scenes surveyed over a block of cells around the object (the "
            "clouds of an adaptive survey; 0.3 of them are partial paths already)",
        ),
    ] = 0.0,
    frontier_share: Annotated[
        float,
        typer.Option(
            min=0.0,
            max=0.7,
            help="share of scenes surveyed along the path the frontier survey drives over them "
            "(the adaptive cart's clouds)",
        ),
    ] = 0.0,
    max_stacks: Annotated[
        int,
        _stack_count("survey each scene with a stack count drawn from 1 to this (1: one stack)"),
    ] = 1,
) -> None:
    """Simulate labelled ScanClouds, train the classifier per grid side, report, save."""
    from cli.train_classifier import NotReusableError, parse_medium_weights, run_training
    from scancloud.shape_data import DataConfig

    try:
        weights = parse_medium_weights(medium_weights or "", DataConfig().media)
    except ValueError as exc:
        raise typer.BadParameter(str(exc), param_hint="--medium-weights") from None
    sides = tuple(int(v) for v in _split(ms))
    seeds = tuple(int(v) for v in _split(data_seeds)) if data_seeds else None
    command = (
        f"scancloud train-classifier --per-cell {per_cell} --ms {ms} --m {m} --epochs {epochs} "
        + (f"--sweep-epochs {sweep_epochs} " if sweep_epochs else "")
        + (f"--members {members} " if members > 1 else "")
        + f"--seed {seed}"
        + (f" --data-seeds {','.join(map(str, seeds))}" if seeds else "")
        + (f" --medium-weights {','.join(f'{k}={w:g}' for k, w in weights)}" if weights else "")
        + (f" --block-share {block_share:g}" if block_share else "")
        + (f" --frontier-share {frontier_share:g}" if frontier_share else "")
        + (f" --max-stacks {max_stacks}" if max_stacks > 1 else "")
    )
    if 0.3 + block_share + frontier_share > 1:
        raise typer.BadParameter(
            f"--block-share {block_share:g} and --frontier-share {frontier_share:g} leave "
            "no room beside the 0.3 of partial paths (their sum is at most 0.7)",
            param_hint="--frontier-share",
        )
    try:
        run_training(
            console,
            checkpoint,
            report,
            per_cell,
            sides,
            m,
            epochs,
            workers,
            seed,
            data,
            command,
            sweep_epochs,
            members,
            seeds,
            reuse_checkpoint,
            weights,
            block_share,
            frontier_share,
            max_stacks,
        )
    except NotReusableError as exc:
        console.print(f"[red]{exc}[/red]", soft_wrap=True)
        raise typer.Exit(2) from None


@app.command("check-classifier")
def check_classifier(
    per_cell: Annotated[int, typer.Option(min=1, help="scenes per (medium, shape) and seed")] = 100,
    data_seeds: Annotated[
        str, typer.Option(help="seeds of the fresh plans, comma separated (not the training's)")
    ] = "3",
    workers: Annotated[int, typer.Option(help="processes simulating the clouds")] = 2,
    checkpoint: Annotated[Path, typer.Option(help="classifier checkpoint to score")] = Path(
        "scancloud/data/classifier.pt"
    ),
    report: Annotated[Path, typer.Option(help="Markdown report to write (and .json)")] = Path(
        "docs/results/classifier_fresh.md"
    ),
    max_stacks: Annotated[
        int | None,
        _stack_count(
            "survey each scene with 1 to this many stacks (default: the checkpoint's data)"
        ),
    ] = None,
    media: Annotated[
        str | None,
        typer.Option(help="only these of the checkpoint's media, comma separated"),
    ] = None,
    full_coverage: Annotated[
        bool, typer.Option(help="survey every scene by the whole lawnmower (no partial paths)")
    ] = False,
    paired_stacks: Annotated[
        int | None,
        _stack_count("survey each scene again at this many stacks and score both surveys"),
    ] = None,
) -> None:
    """Score a classifier on scenes of data seeds it never saw, beside its held-out split."""
    from cli.check_classifier import CheckError, run_check

    try:
        seeds = tuple(int(v) for v in _split(data_seeds))
    except ValueError:
        raise typer.BadParameter(
            f"expected integers separated by commas, got {data_seeds!r}", param_hint="--data-seeds"
        ) from None
    if not seeds:
        raise typer.BadParameter("give at least one seed", param_hint="--data-seeds")
    names = tuple(_split(media)) if media is not None else None
    if names is not None and not names:
        raise typer.BadParameter("give at least one medium", param_hint="--media")
    command = (
        f"scancloud check-classifier --per-cell {per_cell} --data-seeds "
        f"{','.join(map(str, seeds))}"
        + (f" --max-stacks {max_stacks}" if max_stacks else "")
        + (f" --media {','.join(names)}" if names else "")
        + (" --full-coverage" if full_coverage else "")
        + (f" --paired-stacks {paired_stacks}" if paired_stacks else "")
    )
    try:
        run_check(
            console,
            checkpoint,
            report,
            per_cell,
            seeds,
            workers,
            command,
            max_stacks,
            names,
            full_coverage,
            paired_stacks,
        )
    except CheckError as exc:
        console.print(f"[red]{exc}[/red]", soft_wrap=True)
        raise typer.Exit(2) from None


@app.command()
def train(
    steps: Annotated[int, typer.Option(help="environment steps")] = 10_000,
    seed: Annotated[int, typer.Option(help="seed of the whole run")] = 0,
    out: Annotated[Path, typer.Option(help="actor checkpoint to write")] = Path(
        "scancloud/data/policy.pt"
    ),
    report_dir: Annotated[Path, typer.Option(help="folder of the report and plot")] = Path(
        "docs/results"
    ),
    threads: Annotated[int, typer.Option(help="torch threads")] = 1,
    demo_steps: Annotated[
        int | None, typer.Option(help="steps of the frontier demonstrator (default: config's)")
    ] = None,
    pretrain: Annotated[
        int | None, typer.Option(help="pre-training updates on them (default: config's)")
    ] = None,
    base_stacks: Annotated[
        int, typer.Option(min=1, help="stacks of the frontier survey (base and demonstrator)")
    ] = 1,
) -> None:
    """Train the DDPG cart on the adaptive-survey environment; actor, report, returns plot."""
    from cli.train_policy import run_policy_training

    overrides: dict[str, int] = {}
    command = f"scancloud train --steps {steps} --seed {seed}"
    if demo_steps is not None:
        overrides["demo_steps"] = demo_steps
        command += f" --demo-steps {demo_steps}"
    if pretrain is not None:
        overrides["pretrain_updates"] = pretrain
        command += f" --pretrain {pretrain}"
    if base_stacks != 1:
        overrides["base_stacks"] = base_stacks
        command += f" --base-stacks {base_stacks}"
    run_policy_training(console, steps, seed, out, report_dir, command, threads, overrides)


@app.command()
def evaluate(
    scenes: Annotated[int, typer.Option(help="held-out (or validation) scenes")] = 60,
    checkpoint: Annotated[Path, typer.Option(help="DDPG actor")] = Path("scancloud/data/policy.pt"),
    report: Annotated[
        Path | None,
        typer.Option(
            help="Markdown report to write (and .json); default docs/results/evaluation.md, "
            "or evaluation_validation.md with --validation"
        ),
    ] = None,
    line_spacing_m: Annotated[float, typer.Option(help="the lawnmower's line spacing")] = 0.25,
    workers: Annotated[
        int, typer.Option(min=1, help="processes sharing the scenes (same records as one)")
    ] = 2,
    validation: Annotated[
        bool,
        typer.Option(
            "--validation",
            help="score on validation scenes of the training split (to choose between carts)",
        ),
    ] = False,
) -> None:
    """DDPG against a lawnmower, a random walk and its frontier teacher on held-out scenes."""
    from cli.evaluate import run_evaluation

    command = f"scancloud evaluate --scenes {scenes}" + (" --validation" if validation else "")
    if report is None:
        report = Path("docs/results") / (
            "evaluation_validation.md" if validation else "evaluation.md"
        )
    ok = run_evaluation(
        console, scenes, checkpoint, report, line_spacing_m, command, workers, validation
    )
    raise typer.Exit(0 if ok else 1)


@app.command()
def reproduce(
    quick: Annotated[
        bool, typer.Option("--quick", help="the reduced protocol (minutes; the tests run it)")
    ] = False,
    out: Annotated[Path, typer.Option(help="folder of the report, JSON and plots")] = Path(
        "docs/results"
    ),
    seed: Annotated[int, typer.Option(help="seed of the whole run")] = 0,
    workers: Annotated[int, typer.Option(help="processes that simulate clouds")] = 2,
    report_only: Annotated[
        bool, typer.Option("--report-only", help="rewrite the report and plots from its JSON")
    ] = False,
) -> None:
    """Our versions of the paper's Tables II-III and Figs. 5-6, beside its numbers."""
    import dataclasses

    from scancloud.reproduction.pipeline import reproduce as run_reproduction
    from scancloud.reproduction.pipeline import rewrite_report
    from scancloud.reproduction.protocol import FULL, QUICK

    if report_only:
        try:
            console.print(f"report -> {rewrite_report(out)}")
        except FileNotFoundError as exc:
            console.print(f"[red]{exc}[/red]")
            raise typer.Exit(1) from None
        return

    protocol = dataclasses.replace(QUICK if quick else FULL, seed=seed, workers=workers)
    command = "scancloud reproduce" + (" --quick" if quick else "") + f" --seed {seed}"
    run_reproduction(protocol, out, command, log=lambda line: console.print(line, highlight=False))


@app.command()
def bench(
    which: Annotated[
        str,
        typer.Argument(
            help="ingest | query | raw-layout | sim | analysis | clouds | ddpg-pendulum | train"
            " | policy | soak | all"
        ),
    ] = "all",
    quick: Annotated[bool, typer.Option("--quick", help="smaller sizes (for CI)")] = False,
    report: Annotated[
        Path | None,
        typer.Option(
            help="Markdown report to write (default for all: docs/results/bench.md); with it,"
            " a failing benchmark does not stop the others"
        ),
    ] = None,
) -> None:
    """Run benchmarks; each prints its figure beside a baseline measured in the same run.

    With ``--report`` (the default for ``all``) the figures, times and outcomes also go to a
    Markdown report, with the machine and the date.
    """
    from bench.runner import run

    if report is None and which == "all":
        report = Path.cwd() / "docs" / "results" / "bench.md"
    records = run(console, which, quick=quick, report=report)
    raise typer.Exit(1 if any(not r.ok for r in records) else 0)


def _split(value: str) -> list[str]:
    return [v.strip() for v in value.split(",") if v.strip()]


if __name__ == "__main__":
    os.environ.setdefault("PYTHONUNBUFFERED", "1")
    app()
