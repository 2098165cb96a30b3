"""Figs. 17–19 of Luo, Zhu & Zhai (2020): the effect of the slab size on the vehicle-induced response — the
max steel-spring force against η1 = h/W (thickness series P1–P7) and η2 = L/W (length series P8–P15),
both plate theories, and the one-third-octave slab acceleration levels per design; one simulation study per
series (the default metro car at 80 km/h, FRA class 6 with short waves, seed 1, as the presets).

    python examples/size_effect.py [--url URL] [--quick] [--out DIR]

Saves ``size_effect_spring_force.png`` and ``size_effect_third_octave.png``.  The paper: the max spring
force falls from 32.6 to 21.94 kN (thin) and from 32.46 to 20.95 kN (Mindlin) as η1 goes 0.063 → 0.159.
"""

from __future__ import annotations

import argparse
import copy
from typing import Any

import _common as ex
from matplotlib import colormaps

# Per-design overrides: a longer slab needs another number of slabs (the floating section keeps about its
# length) and other observation points (mid-slab), so the length series changes several paths per design.
SERIES = (
    ("thickness", "eta1", "η1 = h/W", ("track.slab.thickness",)),
    ("length", "eta2", "η2 = L/W", ("track.slab.length", "track.n_slabs", "observe.points")),
)
# docs/model.md §8: max spring force (kN) at the two ends of the thickness series.
PAPER_ETA1 = {"kirchhoff": ((0.063, 32.6), (0.159, 21.94)), "mindlin": ((0.063, 32.46), (0.159, 20.95))}


def lookup(request: dict[str, Any], path: str) -> Any:
    node: Any = request
    for part in path.split("."):
        node = node[part]
    return node


def study_series(client: Any, series: str, eta: str, paths: tuple[str, ...], args: argparse.Namespace) -> list[dict]:
    rows = ex.designs(client, series, args.quick)
    base = copy.deepcopy(rows[0]["simulation_request"])
    base["theories"] = list(ex.THEORIES)
    if args.quick:
        base["duration"] = 0.3
    overrides = [{p: lookup(d["simulation_request"], p) for p in paths} for d in rows]
    labels = [d["name"] for d in rows]
    study, results = ex.run_study(client, "simulation", base, overrides, labels, f"size effect, {series}", args.timeout)
    table = ex.table_rows(study)
    out = []
    for d, res in zip(rows, results, strict=True):
        row = table.get(d["name"], {})
        item: dict[str, Any] = {"name": d["name"], "eta": ex.value(row, eta, lambda d=d: d[eta])}
        for th in ex.THEORIES:
            run = ex.theory_run(res, th)
            peak, mean_max = ex.spring_force_maxima(run)
            item[th] = {
                # the table's max spring force (N), else the child's statistics
                "max": ex.value(row, f"{th}.spring_force_max", lambda p=peak: p * 1e3) / 1e3,
                "mean_max": mean_max,
                "acc": ex.value(
                    row,
                    f"{th}.slab_acceleration_max",
                    lambda r=run: r["signals"]["slab_acceleration"]["stats"][
                        r["signals"]["slab_acceleration"]["channels"][0]
                    ]["abs_max"],
                ),
                "bands": ex.third_octave(run, "slab_acceleration"),
            }
        out.append(item)
    return out


def main(args: argparse.Namespace) -> None:
    client = ex.connect(args)
    data = {series: study_series(client, series, eta, paths, args) for series, eta, _, paths in SERIES}

    # Figs. 17–18: max spring force against η1 and η2.
    fig, axes = ex.figure(1, 2, size=(12.0, 4.8))
    for ax, (series, _, eta_label, _) in zip(axes, SERIES, strict=True):
        etas = [d["eta"] for d in data[series]]
        for th in ex.THEORIES:
            style = ex.THEORY_STYLE[th]
            ax.plot(etas, [d[th]["max"] for d in data[series]], marker="o", label=ex.THEORY_LABEL[th], **style)
            if series == "thickness":
                (x0, y0), (x1, y1) = PAPER_ETA1[th]
                ax.plot([x0, x1], [y0, y1], ls="none", marker="s" if th == "mindlin" else "^", mfc="none",
                        color=style["color"], ms=8, label=f"paper, {th}")  # fmt: skip
        for d in data[series]:
            ax.annotate(d["name"], (d["eta"], d["mindlin"]["max"]), textcoords="offset points", xytext=(3, 5),
                        fontsize=7, color="0.35")  # fmt: skip
        ax.set_xlabel(eta_label)
        ax.set_ylabel("max steel-spring force (kN)")
        ax.set_title(f"{series} series")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle("Max steel-spring force of the observed slab against the slab size (paper Figs. 17–18)")
    ex.save(fig, args.out, "size_effect_spring_force.png")

    # Fig. 19: one-third-octave slab acceleration levels per design.
    fig, axes = ex.figure(2, 2, size=(12.0, 8.0), sharey=True)
    cmap = colormaps["viridis"]
    for i, (series, _, eta_label, _) in enumerate(SERIES):
        rows = data[series]
        for j, th in enumerate(ex.THEORIES):
            ax = axes[i][j]
            for k, d in enumerate(rows):
                f, level = d[th]["bands"]
                name = f"{d['name']}: {eta_label.split(' ')[0]} = {d['eta']:.3f}"
                ax.plot(f, level, marker="o", ms=3, lw=1.1, color=cmap(k / max(1, len(rows) - 1)), label=name)
            ex.third_octave_axis(ax, rows[0][th]["bands"][0])
            ax.set_title(f"{series} series, {ex.THEORY_LABEL[th]}", fontsize=10)
            ax.legend(fontsize=7, ncol=2, loc="lower right")
        axes[i][0].set_ylabel("slab acceleration level (dB re 1e-6 m/s²)")
    fig.suptitle("One-third-octave slab acceleration (mid-slab, left rail) per design (paper Fig. 19)")
    ex.save(fig, args.out, "size_effect_third_octave.png")

    for series, eta, _, _ in SERIES:
        headers = [
            *["design", eta.replace("eta", "η"), "max F Mindlin kN", "max F thin kN", "thin-thick %"],
            *["mean max F M/K kN", "max |a| M/K m/s²", "peak level M dB @ Hz", "paper max F M / thin kN"],
        ]
        rows = []
        for d in data[series]:
            m, k = d["mindlin"], d["kirchhoff"]
            fc, peak = ex.peak_band(*m["bands"])
            paper = None
            if series == "thickness":
                for (x, ym), (_, yk) in zip(PAPER_ETA1["mindlin"], PAPER_ETA1["kirchhoff"], strict=True):
                    if abs(d["eta"] - x) < 0.002:
                        paper = f"{ym:g} / {yk:g}"
            rows.append([
                d["name"], f"{d['eta']:.3f}", m["max"], k["max"], 100 * (k["max"] / m["max"] - 1),
                f"{m['mean_max']:.2f} / {k['mean_max']:.2f}", f"{m['acc']:.2f} / {k['acc']:.2f}",
                f"{peak:.1f} @ {fc:g}", paper,
            ])  # fmt: skip
        ex.print_table(f"Size effect, {series} series", headers, rows, 2)
        first, last = data[series][0], data[series][-1]
        for th in ex.THEORIES:
            print(f"{th}: max spring force {first[th]['max']:.2f} -> {last[th]['max']:.2f} kN as {eta} goes "
                  f"{first['eta']:.3f} -> {last['eta']:.3f}")  # fmt: skip
    print("paper: 32.6 -> 21.94 kN (thin), 32.46 -> 20.95 kN (Mindlin) as η1 goes 0.063 -> 0.159")
    if args.quick:
        print("--quick: 0.3 s of travel; the car has not crossed the observed slab of every design, so these numbers "
              "only show that the pipeline works")  # fmt: skip


if __name__ == "__main__":
    ex.run(main, ex.parse_args(__doc__.splitlines()[0], '3 designs per series and "duration": 0.3 s'))
