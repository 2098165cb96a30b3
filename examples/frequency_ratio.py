"""Figs. 13–16 of Luo, Zhu & Zhai (2020): the frequency ratio k_f = f_Mindlin / f_Kirchhoff of the first 50
modes of the free slabs of §5.3, redrawn twice — as the paper computed it (``"basis": "paper"``: 10 beam
functions each way, the decoupled method) and with the default converged basis — next to every k_f value the
paper prints.  One study per basis, from the preset request set ``paper_frequency_ratio``.

    python examples/frequency_ratio.py [--url URL] [--quick] [--out DIR]

Saves ``frequency_ratio.png`` (Figs. 13–15) and ``frequency_ratio_fig16.png`` (Fig. 16).  Prints one line
per printed value: ``k_f Fig. <panel> N=<order>: paper <printed> | paper basis <k> | default <k>``.
"""

from __future__ import annotations

import argparse
import copy
from typing import Any

import _common as ex

SET = "paper_frequency_ratio"
BASES = (("paper", "-", "as the paper computed"), ("default", "--", "converged (default)"))
QUICK_FIGURES = ("Fig. 13", "Fig. 15")


def run_basis(client: Any, rs: dict[str, Any], keep: list[int], basis: str, args: argparse.Namespace) -> list[list]:
    """k_f of every kept design with one basis: one study over the set's requests (``basis`` set in its base)."""
    study = rs["study"]
    base = copy.deepcopy(study["base"])
    base["basis"] = basis
    overrides = [study["overrides"][i] for i in keep]
    labels = [study["labels"][i] for i in keep]
    st, results = ex.run_study(client, "modal_analysis", base, overrides, labels, f"k_f, {basis} basis", args.timeout)
    curve = ex.curve_series(st, "frequency_ratio_vs_order")
    out = []
    for label, res in zip(labels, results, strict=True):
        kf = curve[label][1] if label in curve else res.get("frequency_ratio")
        if not kf or len(kf) < 50 or any(k is None for k in kf):
            raise ex.ExampleError(f"{label} ({basis} basis): fewer than 50 frequency ratios")
        out.append(kf)
    return out


def draw(ax: Any, kf: dict[str, list], printed: dict[str, float], colour: str, name: str) -> None:
    """One slab: k_f with the paper basis (solid, labelled) and the default one (dashed), printed values (★)."""
    for basis, ls, _ in BASES:
        ax.plot(range(1, 51), kf[basis][:50], ls, color=colour, lw=1.2, label=name if basis == "paper" else None)
    for n, v in printed.items():
        ax.plot([int(n)], [v], "*", color=colour, mec="k", ms=11)


def main(args: argparse.Namespace) -> None:
    client = ex.connect(args)
    rs = client.presets()["request_sets"][SET]
    labels = rs["designs"]
    keep = [i for i, lab in enumerate(labels) if not args.quick or lab.startswith(QUICK_FIGURES)]
    kf = {basis: dict(zip(keep, run_basis(client, rs, keep, basis, args), strict=True)) for basis, _, _ in BASES}

    def case(i: int) -> dict[str, list]:
        return {basis: kf[basis][i] for basis in kf}

    # Figs. 13-15: three slabs each.
    fig, axes = ex.figure(1, 3, size=(15.0, 4.8), sharey=True)
    for ax, prefix in zip(axes, ("Fig. 13", "Fig. 14", "Fig. 15"), strict=True):
        members = [i for i in keep if labels[i].startswith(prefix)]
        for j, i in enumerate(members):
            slab = rs["requests"][i]["slab"]
            name = f"{labels[i][5:]} {slab['length']:g}×{slab['width']:g}×{slab['thickness']:g} m"
            draw(ax, case(i), rs["paper_k_f"][i], f"C{j}", name)
        ax.set_title(prefix + (" (not run with --quick)" if not members else ""))
        ax.set_xlabel("mode order N")
        ax.grid(True, alpha=0.3)
        if members:
            ax.legend(fontsize=7, loc="upper right")
    axes[0].set_ylabel("k_f = f_Mindlin / f_Kirchhoff")
    fig.suptitle(
        'Frequency ratio of the free slab: basis "paper" (solid, 10 beam functions each way, decoupled), '
        "the default converged basis (dashed); ★ the values the paper prints"
    )
    ex.save(fig, args.out, "frequency_ratio.png")

    # Fig. 16: four aspect ratios, five thickness ratios each.
    fig, axes = ex.figure(1, 4, size=(18.0, 4.8), sharey=True)
    for ax, panel in zip(axes, "abcd", strict=True):
        members = [i for i in keep if labels[i].startswith(f"Fig. 16({panel})")]
        for j, i in enumerate(members):
            draw(ax, case(i), rs["paper_k_f"][i], f"C{j}", labels[i].split(") ")[-1])
        ax.set_title(f"Fig. 16({panel})" + (" (not run with --quick)" if not members else ""))
        ax.set_xlabel("mode order N")
        ax.grid(True, alpha=0.3)
        if members:
            ax.legend(fontsize=6, loc="upper right")
    axes[0].set_ylabel("k_f = f_Mindlin / f_Kirchhoff")
    fig.suptitle(
        "Fig. 16: k_f for η2 = L/W = 2, 4, 6, 8 and η1 = h/W = 0.05 … 0.25 (solid: paper basis, dashed: converged)"
    )
    ex.save(fig, args.out, "frequency_ratio_fig16.png")

    rows = []
    for i in keep:
        for n, printed in rs["paper_k_f"][i].items():
            a, b = kf["paper"][i][int(n) - 1], kf["default"][i][int(n) - 1]
            print(f"k_f {labels[i]} N={n}: paper {printed:.3f} | paper basis {a:.4f} | default {b:.4f}")
            rows.append([labels[i], n, printed, a, b, 100 * (a / printed - 1), 100 * (b / printed - 1)])
    headers = ["figure", "N", "paper", "paper basis", "default", "paper basis − paper %", "default − paper %"]
    ex.print_table("The k_f values the paper prints (§5.3) against both bases", headers, rows, 4)


if __name__ == "__main__":
    ex.run(main, ex.parse_args(__doc__.splitlines()[0], "Figs. 13 and 15 only (6 slabs)"))
