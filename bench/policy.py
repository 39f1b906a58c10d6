"""The policy server over HTTP: act latency and rate beside a trivial endpoint of the same server.

The server is the real process (``python -m service.policy.main``: uvicorn with uvloop and
httptools, on a free 127.0.0.1 port, the default settings: CPU, one torch thread) on a
checkpoint made here: an untrained DDPG agent of the shipped configuration
(:data:`scancloud.survey_training.POLICY_CONFIG`: the residual actor, hidden 128, 128, on the
frontier survey's base) over the spaces of :class:`scancloud.env.SurveyEnv` (160 observation
values, 3 actions). The weights do not change the work, so an untrained actor costs what a
trained one does.

Measured from this process with one keep-alive httpx client, bodies encoded beforehand (the
figures are the server's and the transport's, not the client's JSON encoding):

* latency of one act (one observation, uniform within the bounds) and of ``GET /v1/health``
  (the baseline: the same server, app and transport, no work), sequential requests in
  :data:`ROUNDS` alternating rounds, p50/p99, and requests/s as their count over their time;
* observations/s of act at batch :data:`BATCH`, sequential, beside the actor's own forward pass
  of the same batch in this process (the baseline of the batch path).

Rates are sequential, not from concurrent clients: on the 2-core development machine four
client threads (one GIL, beside the server) gave fewer requests/s than one client, for the
trivial endpoint and for act alike, so they measured the client, not the server.

Targets: act p99 under :data:`TARGET_P99_MS`; act rate at least :data:`TARGET_RATE_SHARE` of
the health endpoint's.
"""

from __future__ import annotations

import json
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import httpx
import numpy as np
from rich.console import Console

from bench._procs import (
    BenchError,
    figures_table,
    load_avg,
    machine_info,
    percentiles_ms,
    print_machine,
)
from clients.local_service import LocalPolicyServer, ServiceExitedError

ROUNDS = 2
BATCH = 256
TARGET_P99_MS = 10.0
TARGET_RATE_SHARE = 0.5
_BODIES = 64  # distinct single-observation bodies, cycled
_JSON = {"content-type": "application/json"}


def survey_checkpoint(path: Path, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Save an untrained DDPG agent (default config, CPU) over SurveyEnv's spaces at ``path``;
    the observation bounds, float32 (obs_dim,) each.

    The spaces are built as :class:`scancloud.env.SurveyEnv` builds them, without loading its
    classifier.
    """
    from dataclasses import replace

    from gymnasium import spaces

    from scancloud.ddpg import DDPGAgent
    from scancloud.env import EnvConfig
    from scancloud.frontier import FrontierConfig
    from scancloud.observation import observation_bounds
    from scancloud.survey_training import POLICY_CONFIG

    low, high = observation_bounds(EnvConfig().observation)
    cfg = replace(POLICY_CONFIG, device="cpu", base_args=FrontierConfig().to_dict())
    agent = DDPGAgent(
        cfg,
        spaces.Box(low, high, dtype=np.float32),
        spaces.Box(-1.0, 1.0, shape=(3,), dtype=np.float32),
        seed=seed,
    )
    agent.save(path)
    return low, high


def _sequential(call: Callable[[httpx.Client, int], httpx.Response], url: str, n: int) -> Any:
    """Seconds of each of ``n`` sequential requests on one keep-alive client (after a warm-up)."""
    out = np.empty(n)
    with httpx.Client(base_url=url, timeout=30.0) as http:
        for i in range(min(50, n)):
            call(http, i).raise_for_status()
        for i in range(n):
            t = time.perf_counter()
            r = call(http, i)
            out[i] = time.perf_counter() - t
            if r.status_code != 200:
                raise BenchError(f"{r.request.url}: HTTP {r.status_code}: {r.text[:200]}")
    return out


def _forward_rate(checkpoint: Path, obs: np.ndarray, repeats: int) -> float:
    """Observations/s of the actor's forward pass on ``obs`` in this process (1 torch thread)."""
    import torch

    from scancloud.ddpg import DDPGAgent

    before = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        actor = DDPGAgent.load(checkpoint, device="cpu", actor_only=True).actor.eval()
        x = torch.from_numpy(obs)
        with torch.inference_mode():
            actor(x)
            t = time.perf_counter()
            for _ in range(repeats):
                actor(x)
            return repeats * len(obs) / (time.perf_counter() - t)
    finally:
        torch.set_num_threads(before)


def measure(url: str, low: np.ndarray, high: np.ndarray, quick: bool) -> dict[str, Any]:
    """Latencies, rates and batch throughput of a running policy server at ``url``."""
    rng = np.random.default_rng(0)
    n_lat, n_batch = (400, 10) if quick else (4000, 60)
    singles = [
        json.dumps({"observation": rng.uniform(low, high).astype(np.float32).tolist()}).encode()
        for _ in range(_BODIES)
    ]
    batch_obs = rng.uniform(low, high, (4, BATCH, low.size)).astype(np.float32)
    batches = [json.dumps({"observations": b.tolist()}).encode() for b in batch_obs]

    def act(http: httpx.Client, i: int) -> httpx.Response:
        return http.post("/v1/policy/act", content=singles[i % _BODIES], headers=_JSON)

    def health(http: httpx.Client, i: int) -> httpx.Response:
        return http.get("/v1/health")

    def act_batch(http: httpx.Client, i: int) -> httpx.Response:
        return http.post("/v1/policy/act", content=batches[i % len(batches)], headers=_JSON)

    lat: dict[str, list[np.ndarray]] = {"health": [], "act": []}
    for _ in range(ROUNDS):  # alternating rounds, so drift of the machine hits both alike
        lat["health"].append(_sequential(health, url, n_lat // ROUNDS))
        lat["act"].append(_sequential(act, url, n_lat // ROUNDS))
    seconds = {k: np.concatenate(v) for k, v in lat.items()}
    batch = _sequential(act_batch, url, n_batch)
    return {
        "latency": {k: percentiles_ms(v) for k, v in seconds.items()},
        "rate": {k: float(len(v) / v.sum()) for k, v in seconds.items()},
        "batch": {**percentiles_ms(batch), "obs_per_s": float(BATCH * len(batch) / batch.sum())},
        "batch_obs": batch_obs[0],
        "requests": {"latency": n_lat, "batch": n_batch},
    }


def main(console: Console, quick: bool = False) -> dict:
    info = machine_info()
    print_machine(console, info, f"bench policy ({'quick' if quick else 'full'})")
    with tempfile.TemporaryDirectory(prefix="scancloud-bench-policy-") as tmp:
        checkpoint = Path(tmp) / "policy.pt"
        low, high = survey_checkpoint(checkpoint)
        server = LocalPolicyServer(checkpoint, Path(tmp) / "policy-server.log")
        try:
            started = server.start().wait_ready()
            with httpx.Client(base_url=server.url) as http:
                model = http.get("/v1/policy").json()
            console.print(
                f"policy server: {server.url}, ready in {started:.1f} s; untrained actor "
                f"{model['hidden']}"
                + (f" on the base {model['base_policy']}" if model.get("base_policy") else "")
                + f" over SurveyEnv's spaces ({low.size} observation values, "
                f"3 actions), model {model['model_version']}, device {model['device']}, "
                f"{model['torch_threads']} torch thread(s)",
                soft_wrap=True,
            )
            r = measure(server.url, low, high, quick)
        except (ServiceExitedError, httpx.HTTPError) as exc:
            tail = server.log_tail()
            raise BenchError(f"bench policy: {exc}\n--- server log ---\n{tail}") from None
        finally:
            server.stop()
        forward = _forward_rate(checkpoint, r.pop("batch_obs"), 30 if quick else 200)
        forward_one = _forward_rate(checkpoint, np.zeros((1, low.size), np.float32), 2000)
    lat, rate, batch, n = r["latency"], r["rate"], r["batch"], r["requests"]

    def ms(v: float) -> str:
        return f"{v:.2f}"

    rows = [
        [
            "GET /v1/health (baseline)",
            ms(lat["health"]["p50_ms"]),
            ms(lat["health"]["p99_ms"]),
            f"{rate['health']:,.0f}",
            "",
        ],
        [
            "act, 1 observation",
            ms(lat["act"]["p50_ms"]),
            ms(lat["act"]["p99_ms"]),
            f"{rate['act']:,.0f}",
            f"{rate['act']:,.0f}",
        ],
        [
            f"act, batch {BATCH}",
            ms(batch["p50_ms"]),
            ms(batch["p99_ms"]),
            f"{1e3 / batch['mean_ms']:,.0f}",
            f"{batch['obs_per_s']:,.0f}",
        ],
        ["actor forward in-process, 1 obs", "", "", "", f"{forward_one:,.0f}"],
        [f"actor forward in-process, {BATCH} obs", "", "", "", f"{forward:,.0f}"],
    ]
    console.print(
        figures_table(
            "Policy server over HTTP (one process; one keep-alive httpx client)",
            ["", "p50, ms", "p99, ms", "req/s", "obs/s"],
            rows,
        )
    )
    console.print(
        f"{n['latency']:,} sequential requests to each of health and act ({ROUNDS} alternating "
        f"rounds), {n['batch']} batch requests; the client runs on the same {info['nproc']} "
        "cores as the server; the in-process forward passes (1 torch thread) are the baseline "
        "of the batch path",
        soft_wrap=True,
    )
    share = rate["act"] / rate["health"]
    p99_met = lat["act"]["p99_ms"] < TARGET_P99_MS
    rate_met = share >= TARGET_RATE_SHARE
    console.print(
        f"target act p99 < {TARGET_P99_MS:g} ms: "
        + ("[green]met[/green]" if p99_met else "[red]not met[/red]")
        + f" ({lat['act']['p99_ms']:.2f} ms)"
    )
    console.print(
        f"target act rate >= {TARGET_RATE_SHARE:.0%} of the trivial endpoint's: "
        + ("[green]met[/green]" if rate_met else "[red]not met[/red]")
        + f" ({share:.0%}: {rate['act']:,.0f} against {rate['health']:,.0f} req/s); "
        f"load avg (1 min) now {load_avg()}",
        soft_wrap=True,
    )
    console.print(
        f"batch {BATCH}: {batch['obs_per_s']:,.0f} observations/s over HTTP, "
        f"{batch['obs_per_s'] / forward:.0%} of the actor's own forward pass (JSON decoding "
        "of the 40,960 values dominates)",
        soft_wrap=True,
    )
    return {
        "machine": info,
        "results": r,
        "forward_obs_per_s": {"1": forward_one, str(BATCH): forward},
        "act_rate_share": share,
        "target_p99_ms": TARGET_P99_MS,
        "target_rate_share": TARGET_RATE_SHARE,
        "targets_met": p99_met and rate_met,
    }
