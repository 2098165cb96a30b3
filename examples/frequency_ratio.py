"""Figs. 13–16 of Luo, Zhu & Zhai (2020): the frequency ratio k_f = f_Mindlin / f_Kirchhoff against the mode
order, for the thickness series (P1–P7, η1 = h/W) and the length series (P8–P15, η2 = L/W) of Table 2,
free (FFFF) slab, both theories in each modal analysis; one study per series.

    python examples/frequency_ratio.py [--url URL] [--quick] [--out DIR]

Saves ``frequency_ratio.png``.  The paper: k_f falls with the mode order and with η1, and rises with η2.
"""

from __future__ import annotations

import argparse
import copy
from typing import Any

import _common as ex
from matplotlib import colormaps
from matplotlib.ticker import MaxNLocator

SERIES = (
    ("thickness", "eta1", "η1 = h/W", "slab.thickness", "thickness"),
    ("length", "eta2", "η2 = L/W", "slab.length", "length"),
)


def mean(values: list[float]) -> float:
    return sum(values) / len(values)


def study_series(client: Any, series: str, eta: str, path: str, key: str, args: argparse.Namespace) -> list[dict]:
    """One study over a series; η from the study table, k_f per order from its ``frequency_ratio_vs_order``
    curve (each child's ``frequency_ratio`` where the study does not give them)."""
    rows = ex.designs(client, series, args.quick)
    base = copy.deepcopy(rows[0]["modal_analysis_request"])
    if args.quick:
        base["n_modes"] = 10
    overrides = [{path: d[key]} for d in rows]
    labels = [d["name"] for d in rows]
    study, results = ex.run_study(
        client, "modal_analysis", base, overrides, labels, f"frequency ratio, {series}", args.timeout
    )
    table = ex.table_rows(study)
    curve = ex.curve_series(study, "frequency_ratio_vs_order")
    out = []
    for d, res in zip(rows, results, strict=True):
        kf = curve[d["name"]][1] if d["name"] in curve else res.get("frequency_ratio")
        if not kf or any(k is None for k in kf):
            raise ex.ExampleError(f"{d['name']}: no frequency ratio in the study curve nor in the modal result")
        eta_value = ex.value(table.get(d["name"], {}), eta, lambda d=d: d[eta])
        out.append({"name": d["name"], "eta": eta_value, "kf": kf})
    return out


def trend(values: list[float], rising: bool) -> str:
    """Whether a sequence moves the expected way: strictly, mostly, or not."""
    steps = [b - a for a, b in zip(values, values[1:], strict=False)]
    good = sum((s > 0) == rising for s in steps)
    if good == len(steps):
        return "yes"
    return "mostly" if good > len(steps) / 2 else "no"


def main(args: argparse.Namespace) -> None:
    client = ex.connect(args)
    fig, axes = ex.figure(1, 2, size=(12.0, 4.8), sharey=True)
    summary = {}
    for ax, (series, eta, eta_label, path, key) in zip(axes, SERIES, strict=True):
        data = study_series(client, series, eta, path, key, args)
        summary[series] = data
        cmap = colormaps["viridis"]
        for i, d in enumerate(data):
            order = list(range(1, len(d["kf"]) + 1))
            colour = cmap(i / max(1, len(data) - 1))
            label = f"{d['name']}: {eta_label.split(' ')[0]} = {d['eta']:.3f}"
            ax.plot(order, d["kf"], "o-", ms=3.5, lw=1.2, color=colour, label=label)
        ax.set_xlabel("mode order N (sorted elastic modes)")
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
        ax.set_title(f"{series} series ({eta_label})")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8, loc="lower left")
    axes[0].set_ylabel("k_f = f_Mindlin / f_Kirchhoff")
    fig.suptitle("Frequency ratio of the free slab, thick over thin plate (paper Figs. 13–16)")
    ex.save(fig, args.out, "frequency_ratio.png")

    for series, eta, eta_label, _, _ in SERIES:
        data = summary[series]
        n = len(data[0]["kf"])
        picks = sorted({1, 5, 10, n} & set(range(1, n + 1)))
        headers = ["design", eta.replace("eta", "η"), *[f"k_f({k})" for k in picks], "mean k_f", "falls with N?"]
        rows = []
        for d in data:
            half = len(d["kf"]) // 2
            falls = "yes" if mean(d["kf"][half:]) < mean(d["kf"][:half]) else "no"
            rows.append([d["name"], d["eta"], *[d["kf"][k - 1] for k in picks], mean(d["kf"]), falls])
        ex.print_table(f"Frequency ratio, {series} series (paper: falls with the mode order)", headers, rows, 4)
        means = [mean(d["kf"]) for d in data]
        rising = series == "length"
        print(
            f"mean k_f against {eta} ({eta_label}): {' -> '.join(f'{m:.4f}' for m in means)}; "
            f"paper: {'rises' if rising else 'falls'} with {eta} -> here: {trend(means, rising)}"
        )


if __name__ == "__main__":
    ex.run(main, ex.parse_args(__doc__.splitlines()[0], "3 designs per series and n_modes 10"))
