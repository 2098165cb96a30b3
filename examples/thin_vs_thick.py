"""Figs. 10–12 of Luo, Zhu & Zhai (2020): thin (Kirchhoff) against thick (Mindlin) plate slab under the
moving car, in one simulation with ``"theories": ["mindlin", "kirchhoff"]`` (both on the same irregularity
sample): the reference slab P7 (9.06 × 3.15 × 0.5 m), the default metro car at 80 km/h, FRA class 6 with
short waves, seed 1 — the preset ``simulation_request`` of P7 from ``GET /v1/presets``.

    python examples/thin_vs_thick.py [--url URL] [--quick] [--out DIR]

Saves ``thin_vs_thick_histories.png`` (slab acceleration and the most loaded spring's force, both theories)
and ``thin_vs_thick_third_octave.png`` (one-third-octave levels of the slab acceleration, both theories).
"""

from __future__ import annotations

import argparse
import copy

import _common as ex

DESIGN = "P7"
MAX_POINTS = 2500

# docs/model.md §8 (* derived from the paper's relative statements: thin-plate max / mean spring force 7.78 % /
# 6.78 % above Mindlin; Mindlin slab acceleration max 5.29 m/s², about 1.11 × thin).
PAPER = {
    "max spring force (kN)": (18.97 / 1.0778, 18.97),
    "mean of the spring-force maxima (kN)": (17.32 / 1.0678, 17.32),
    "max |slab acceleration| (m/s²)": (5.29, 5.29 / 1.11),
}


def main(args: argparse.Namespace) -> None:
    client = ex.connect(args)
    design = next(d for d in client.presets()["designs"]["items"] if d["name"] == DESIGN)
    request = copy.deepcopy(design["simulation_request"])
    request["theories"] = list(ex.THEORIES)
    if args.quick:
        request["duration"] = 0.3
    job = client.simulation(request, timeout=args.timeout)
    result = job.result if job.result is not None else client.result(job.id)
    runs = {th: ex.theory_run(result, th) for th in ex.THEORIES}

    acc_channel = runs["mindlin"]["signals"]["slab_acceleration"]["channels"][0]
    spring_stats = runs["mindlin"]["signals"]["spring_force"]["stats"]
    spring = max(spring_stats, key=lambda ch: spring_stats[ch]["max"])

    # Figs. 10–11: time histories.
    fig, (ax_a, ax_f) = ex.figure(2, 1, size=(10.0, 6.8), sharex=True)
    for th in ex.THEORIES:
        style = ex.THEORY_STYLE[th]
        acc = client.signal(job.id, "slab_acceleration", channel=acc_channel, max_points=MAX_POINTS, theory=th)
        ax_a.plot(acc["time"], acc["values"][acc_channel], lw=0.6, label=ex.THEORY_LABEL[th], **style)
        sf = client.signal(job.id, "spring_force", channel=spring, max_points=MAX_POINTS, theory=th)
        ax_f.plot(sf["time"], [v / 1e3 for v in sf["values"][spring]], lw=1.0, label=ex.THEORY_LABEL[th], **style)
    ax_a.set_ylabel("slab acceleration (m/s², z down)")
    ax_a.set_title(f"slab acceleration at {acc_channel} of the observed slab")
    ax_f.set_ylabel("spring force (kN)")
    ax_f.set_title(f"force of spring {spring} (the most loaded one; vehicle-induced part)")
    ax_f.set_xlabel("time (s)")
    for ax in (ax_a, ax_f):
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8, loc="upper right")
    fig.suptitle(f"Thin vs thick plate slab, {DESIGN}, metro car at 80 km/h (paper Figs. 10–11)")
    ex.save(fig, args.out, "thin_vs_thick_histories.png")

    # Fig. 12: one-third-octave levels of the slab acceleration.
    fig, ax = ex.figure(size=(10.0, 4.8))
    bands = {}
    for th in ex.THEORIES:
        f, level = ex.third_octave(runs[th], "slab_acceleration", acc_channel)
        bands[th] = (f, level)
        ax.plot(f, level, marker="o", ms=4, label=ex.THEORY_LABEL[th], **ex.THEORY_STYLE[th])
    ax.axvline(63, color="0.5", lw=0.8, ls=":")
    ax.plot([63], [116.8], "k*", ms=10, label="paper: peak 116.8 dB near 63 Hz")
    ex.third_octave_axis(ax, bands["mindlin"][0])
    reference = runs["mindlin"]["signals"]["slab_acceleration"]["third_octave"][acc_channel]["level"]
    ax.set_ylabel(f"slab acceleration level ({reference})")
    ax.set_title(f"One-third-octave slab acceleration at {acc_channel}, {DESIGN} (paper Fig. 12)")
    ax.legend(fontsize=8)
    ex.save(fig, args.out, "thin_vs_thick_third_octave.png")

    # The numbers plotted, next to the paper's.
    values = {}
    for th in ex.THEORIES:
        peak, mean_max = ex.spring_force_maxima(runs[th])
        acc_max = runs[th]["signals"]["slab_acceleration"]["stats"][acc_channel]["abs_max"]
        values[th] = [peak, mean_max, acc_max]
    rows = []
    for i, (label, (paper_m, paper_k)) in enumerate(PAPER.items()):
        m, k = values["mindlin"][i], values["kirchhoff"][i]
        rows.append([label, m, k, 100 * (k / m - 1), paper_m, paper_k, 100 * (paper_k / paper_m - 1)])
    wr = [max(s["max"] for s in run["signals"]["wheel_rail_vertical_force"]["stats"].values()) for run in runs.values()]
    rows.append(["max wheel-rail force (kN)", wr[0] / 1e3, wr[1] / 1e3, 100 * (wr[1] / wr[0] - 1), None, None, None])
    for f_max, what in ((float("inf"), "all bands"), (200.0, "bands ≤ 200 Hz")):
        peaks = [ex.peak_band(*bands[th], f_max) for th in ex.THEORIES]
        cells = [f"{level:.1f} @ {fc:g}" for fc, level in peaks]
        rows.append([f"peak slab level, {what} (dB @ Hz)", *cells, None, "116.8 @ 63", None, None])
    headers = ["quantity", "Mindlin", "Kirchhoff", "thin-thick %", "paper Mindlin", "paper thin", "paper %"]
    title = f"Thin vs thick, {DESIGN} (paper values with * derived from its ratios: Mindlin spring forces, thin a)"
    ex.print_table(title, headers, rows, 2)
    ratio = values["mindlin"][2] / values["kirchhoff"][2]
    print(f"Mindlin / thin max slab acceleration: {ratio:.3f} (paper ≈ 1.11)")


if __name__ == "__main__":
    ex.run(main, ex.parse_args(__doc__.splitlines()[0], '"duration": 0.3 s'))
