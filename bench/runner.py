"""Dispatch of ``scancloud bench``."""

from __future__ import annotations

from rich.console import Console


def run(console: Console, which: str, quick: bool = False) -> None:
    from bench import (
        analysis,
        ddpg_pendulum,
        ingest,
        policy,
        query,
        raw_layout,
        sim,
        soak,
        train,
    )

    benches = {
        "ingest": ingest.main,
        "query": query.main,
        "raw-layout": raw_layout.main,
        "sim": sim.main,
        "analysis": analysis.main,
        "ddpg-pendulum": ddpg_pendulum.main,
        "train": train.main,
        "policy": policy.main,
        "soak": soak.main,
    }
    names = list(benches) if which == "all" else [which]
    for name in names:
        if name not in benches:
            raise SystemExit(f"unknown benchmark {name!r}; choose from {', '.join(benches)} or all")
        benches[name](console, quick=quick)
