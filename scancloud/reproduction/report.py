"""The reproduction's Markdown tables (beside the paper's numbers) and PNG plots."""

from __future__ import annotations

import itertools
import math
from pathlib import Path
from typing import Any

from scancloud.reproduction import paper

COMMENT_TABLE_II = (
    "Our carts learn from demonstrations of the frontier survey (behaviour cloning, then "
    "DDPG with a Q-filtered cloning term), so the reward choice changes only what the critic "
    "adds on top of the same teacher; the paper trains from scratch, where the reward is "
    "all the signal. Accuracy here is the share of held-out scenes whose last analysis named "
    "the true class (empty scenes included), with our classifier, which differs from the "
    "paper's; the lawnmower row is the same scenes surveyed without learning."
)
COMMENT_TABLE_III = (
    "Steps count DDPG learning steps after the demonstrations and pre-training, which every "
    "run shares, so they are not the paper's steps from scratch; each grid side's classifier "
    "is trained on the protocol's small data set, not the shipped one; and each evaluation "
    "is the mean of few episodes, so a curve's noise can hide a trend the rule would see."
)
COMMENT_FIG5 = (
    "In the Peplinski model the soil's conductivity scales with its pore space "
    "(rho_s - rho_b), so at a fixed water fraction a denser soil attenuates less, not more, "
    "whatever its permittivity; the attenuation column says which way each point went."
)
COMMENT_FIG6 = (
    "Accuracy against m from classifiers trained on the protocol's data set; the shipped "
    "classifier's sweep on 11,200 clouds is in docs/results/classifier.md."
)


def _mean(values: list[float]) -> float:
    known = [v for v in values if v is not None and not math.isnan(v)]
    return sum(known) / len(known) if known else math.nan


def _pct(v: float | None) -> str:
    return "n/a" if v is None or (isinstance(v, float) and math.isnan(v)) else f"{100 * v:.1f}"


def _row(cells: list[str]) -> str:
    return "| " + " | ".join(cells) + " |"


def _header(cells: list[str]) -> list[str]:
    return [_row(cells), "|" + "---|" * len(cells)]


def table_ii_markdown(r: dict[str, Any]) -> list[str]:
    """Table II, ours beside the paper's (accuracy, %)."""
    media = [m for m in paper.MEDIA if m in next(iter(r["accuracy"].values()), {})]
    titles = [paper.MEDIUM_TITLES[m] for m in media]
    lines = ["## Table II: classification accuracy per reward choice (%)", ""]
    lines += _header(
        ["reward", *[f"{t} (ours)" for t in titles], *[f"{t} (paper)" for t in titles]]
    )
    for name, acc in r["accuracy"].items():
        ours = [_pct(acc.get(m)) for m in media]
        theirs = paper.TABLE_II.get(name)
        ref = [f"{theirs[paper.MEDIA.index(m)]:.1f}" if theirs else "-" for m in media]
        lines.append(_row([name, *ours, *ref]))
    lines += ["", table_ii_summary(r["accuracy"]), ""]
    lines += [f"Held-out scenes per medium: {r['scenes_per_medium']}. {COMMENT_TABLE_II}", ""]
    return lines


def table_ii_summary(accuracy: dict[str, dict[str, float]]) -> str:
    """What Table II shows against the paper's ranking of the reward choices."""
    means = {k: _mean(list(v.values())) for k, v in accuracy.items()}
    ours = sorted((k for k in paper.TABLE_II if k in means), key=lambda k: -means[k])
    theirs = sorted(paper.TABLE_II, key=lambda k: -_mean(list(paper.TABLE_II[k])))
    text = "Mean over the media: " + ", ".join(f"{k} {_pct(means[k])} %" for k in means) + ". "
    text += f"The paper ranks {' > '.join(theirs)}; ours {' > '.join(ours)}"
    text += " (the same)." if ours == theirs else " (not the same)."
    lawn = means.get("lawnmower")
    if lawn is not None and all(means[k] < lawn for k in ours):
        text += f" Every learned cart is below the lawnmower on the same scenes ({_pct(lawn)} %)."
    return text


def table_iii_markdown(runs: list[dict[str, Any]], rule: str) -> list[str]:
    """Table III, ours beside the paper's (steps to convergence)."""
    media = [m for m in paper.MEDIA if runs and m in runs[0]["settling"]]
    titles = [paper.MEDIUM_TITLES[m] for m in media]
    lines = ["## Table III: time steps to convergence per grid side", ""]
    lines += _header(["grid", *[f"{t} (ours)" for t in titles], *[f"{t} (paper)" for t in titles]])
    for run in runs:
        m = run["m"]
        ours = [
            f"{run['settling'][md]:,}" + ("" if run["settled"][md] else " (>=)") for md in media
        ]
        theirs = paper.TABLE_III.get(m)
        ref = [f"{theirs[paper.MEDIA.index(md)]:,.0f}" if theirs else "-" for md in media]
        lines.append(_row([f"{m} x {m} x {m}", *ours, *ref]))
    lines += ["", table_iii_summary(runs, media), ""]
    lines += [f"Convergence rule: {rule} {COMMENT_TABLE_III}", ""]
    return lines


def table_iii_summary(runs: list[dict[str, Any]], media: list[str]) -> str:
    """How many curves settled within the run, and which grid settled first per medium."""
    settled = sum(run["settled"][md] for run in runs for md in media)
    text = f"{settled} of {len(runs) * len(media)} curves settled before the end of the run."
    firsts = []
    for md in media:
        done = [run for run in runs if run["settled"][md]]
        if done:
            best = min(done, key=lambda run: run["settling"][md])
            firsts.append(f"{paper.MEDIUM_TITLES[md]} m = {best['m']}")
    if firsts:
        text += " Earliest settled grid: " + ", ".join(firsts) + " (paper: m = 8 everywhere)."
    return text


def fig5_markdown(points: list[dict[str, Any]]) -> list[str]:
    """Fig. 5's numbers as a table."""
    lines = ["## Fig. 5: detection rate against bulk density and volumetric water", ""]
    lines.append("![Fig. 5](fig5_detection.png)")
    lines.append("")
    lines += _header(
        [
            "sweep",
            "bulk density (g/cm^3)",
            "water",
            "eps_r",
            "sigma (S/m)",
            "attenuation (dB/m)",
            "scenes",
            "detected (%)",
            "echoes (%)",
        ]
    )
    for p in points:
        lines.append(
            _row(
                [
                    p["parameter"],
                    f"{p['bulk_density_g_cm3']:.2f}",
                    f"{p['water_fraction']:.2f}",
                    f"{p['eps_r']:.2f}",
                    f"{p['sigma_s_per_m']:.3f}",
                    f"{p['attenuation_db_per_m']:.1f}",
                    str(p["scenes"]),
                    _pct(p["detected"]),
                    _pct(p["echoes"]),
                ]
            )
        )
    lines += ["", fig5_summary(points), ""]
    lines += [
        "Detected: the classifier named an object; echoes: the object made at least 8 "
        f"picked points. The paper gives no numbers, only curves falling with both. {COMMENT_FIG5}",
        "",
    ]
    return lines


def fig5_summary(points: list[dict[str, Any]]) -> str:
    """Which way detection went along each sweep, against the paper's falling curves."""
    parts = []
    for param, what, unit in (
        ("bulk_density", "bulk density", " g/cm^3"),
        ("water", "volumetric water", ""),
    ):
        pts = sorted((p for p in points if p["parameter"] == param), key=lambda p: p["value"])
        if len(pts) < 2:
            continue
        a, b = pts[0], pts[-1]
        way = (
            "fell"
            if b["detected"] < a["detected"]
            else "rose"
            if b["detected"] > a["detected"]
            else "stayed"
        )
        low = min(pts, key=lambda p: p["detected"])
        parts.append(
            f"as {what} rose from {a['value']:g} to {b['value']:g}{unit}, detection {way} "
            f"({_pct(a['detected'])} % -> {_pct(b['detected'])} %, lowest {_pct(low['detected'])} "
            f"% at {low['value']:g}; attenuation {a['attenuation_db_per_m']:.1f} -> "
            f"{b['attenuation_db_per_m']:.1f} dB/m)"
        )
    text = "; ".join(parts) + "."
    return text[0].upper() + text[1:] if parts else ""


def fig6_markdown(r: dict[str, Any]) -> list[str]:
    """Fig. 6's numbers as a table."""
    ms = list(r["accuracy"])
    media = [m for m in paper.MEDIA if m in r["accuracy_by_medium"][ms[0]]]
    lines = ["## Fig. 6: held-out accuracy against the grid side m (%)", ""]
    lines += ["![Fig. 6](fig6_grid_size.png)", ""]
    lines += _header(["m", "all media", *[paper.MEDIUM_TITLES[m] for m in media]])
    for m in ms:
        by = r["accuracy_by_medium"][m]
        lines.append(_row([m, _pct(r["accuracy"][m]), *[_pct(by.get(md)) for md in media]]))
    best = max(ms, key=lambda m: r["accuracy"][m])
    rising = all(r["accuracy"][a] <= r["accuracy"][b] for a, b in itertools.pairwise(ms))
    lines += [
        "",
        f"Accuracy peaks at m = {best} ({_pct(r['accuracy'][best])} %) and "
        + (
            "rises with m throughout, as in the paper."
            if rising
            else "does not rise with m throughout, unlike the paper's Fig. 6."
        ),
        "",
        f"Data set: {r['n_samples']} clouds, {r['n_test']} held out (partial coverage included; "
        f"the accuracy is over the held-out clouds of full coverage). The paper shows accuracy "
        f"rising with m, without numbers. {COMMENT_FIG6}",
        "",
    ]
    return lines


def results_markdown(results: dict[str, Any]) -> str:
    """The whole report (``docs/results/reproduction.md``)."""
    lines = [
        "# Reproduction of the paper's evaluation",
        "",
        f"Made by `{results['command']}` ({results['protocol']['name']} protocol) in "
        f"{results['seconds'] / 60:.1f} min on {results['machine']}, {results['date']}.",
        "",
        "Protocol: " + ", ".join(f"{k} {v}" for k, v in results["protocol"].items()) + ".",
        "",
    ]
    lines += table_ii_markdown(results["table_ii"])
    lines += table_iii_markdown(results["table_iii"], results["convergence_rule"])
    lines += ["![Table III curves](table3_curves.png)", ""]
    lines += fig5_markdown(results["fig5"])
    lines += fig6_markdown(results["fig6"])
    return "\n".join(lines) + "\n"


def write_plots(results: dict[str, Any], out: Path) -> list[Path]:
    """Fig. 5, Fig. 6 and the Table III evaluation curves as PNGs in ``out``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    paths = []
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.5))
    for ax, param, label in zip(
        axes,
        ("bulk_density", "water"),
        ("bulk density (g/cm$^3$)", "volumetric water fraction"),
        strict=True,
    ):
        pts = [p for p in results["fig5"] if p["parameter"] == param]
        xs = [p["value"] for p in pts]
        ax.plot(xs, [100 * p["detected"] for p in pts], "o-", label="classifier names an object")
        ax.plot(xs, [100 * p["echoes"] for p in pts], "s--", label="object echoes picked")
        ax.set_xlabel(label)
        ax.set_ylabel("detection rate (%)")
        ax.set_ylim(-2, 102)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.suptitle("Fig. 5: detection in the heterogeneous Peplinski soil")
    fig.tight_layout()
    paths.append(out / "fig5_detection.png")
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)

    r6 = results["fig6"]
    ms = [int(m) for m in r6["accuracy"]]
    fig, ax = plt.subplots(figsize=(5, 3.5))
    for md in paper.MEDIA:
        ys = [r6["accuracy_by_medium"][str(m)].get(md) for m in ms]
        if all(y is not None for y in ys):
            ax.plot(ms, [100 * y for y in ys], "o-", label=paper.MEDIUM_TITLES[md])
    ax.plot(ms, [100 * r6["accuracy"][str(m)] for m in ms], "k^-", lw=2, label="all media")
    ax.set_xlabel("grid side m")
    ax.set_ylabel("held-out accuracy (%)")
    ax.set_xticks(ms)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title("Fig. 6: accuracy against grid size")
    fig.tight_layout()
    paths.append(out / "fig6_grid_size.png")
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)

    runs = results["table_iii"]
    media = [m for m in paper.MEDIA if runs and m in runs[0]["returns"]]
    fig, axes = plt.subplots(1, max(len(media), 1), figsize=(3.2 * max(len(media), 1), 3.2))
    axes = list(axes) if len(media) > 1 else [axes]
    for ax, md in zip(axes, media, strict=False):
        for run in runs:
            ax.plot(run["steps"], run["returns"][md], label=f"m = {run['m']}")
            ax.axvline(run["settling"][md], ls=":", lw=0.8, color=ax.lines[-1].get_color())
        ax.set_title(paper.MEDIUM_TITLES[md])
        ax.set_xlabel("learning steps")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("evaluation return")
    axes[0].legend(fontsize=7)
    fig.suptitle("Table III: evaluation return while learning (dotted: settling step)")
    fig.tight_layout()
    paths.append(out / "table3_curves.png")
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)
    return paths
