"""Figures: the automaton drawn as a graph, and Fig. 7 (reduced vs exhaustive mode counts)."""
from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from .automaton import STABLE, Automaton, build_automaton, build_exhaustive, generic_arms, mode_count  # noqa: E402

_EDGE_STYLE = {
    "move": dict(color="tab:blue", style="dashed"),
    "handoff_transfer": dict(color="black", style="solid"),
    "handoff_handoff": dict(color="tab:green", style="dotted"),
}


def plot_automaton(automaton: Automaton, path: str | Path) -> None:
    """Stable states on a circle, each handoff between its two stable states (like Fig. 6)."""
    stable = [i for i, s in enumerate(automaton.states) if s.kind == STABLE]
    pos: dict[int, tuple[float, float]] = {}
    for j, i in enumerate(stable):
        a = 2 * math.pi * j / max(1, len(stable)) + math.pi / 2
        pos[i] = (math.cos(a), math.sin(a))
    set_index = {automaton.states[i].arm_sets[0]: i for i in stable}
    for i, s in enumerate(automaton.states):
        if s.kind != STABLE:
            (x1, y1), (x2, y2) = (pos[set_index[a]] for a in s.arm_sets)
            pos[i] = (0.55 * (x1 + x2) / 2, 0.55 * (y1 + y2) / 2)
    fig, ax = plt.subplots(figsize=(8, 8))
    for e in automaton.edges:
        if e.source == e.target:
            continue
        (x1, y1), (x2, y2) = pos[e.source], pos[e.target]
        st = _EDGE_STYLE[e.type]
        ax.plot([x1, x2], [y1, y2], color=st["color"], linestyle=st["style"], linewidth=1, zorder=1)
    for i, s in enumerate(automaton.states):
        x, y = pos[i]
        big = s.kind == STABLE
        ax.scatter([x], [y], s=900 if big else 350, c="tab:orange" if big else "white",
                   edgecolors="black", zorder=2)
        ax.annotate(s.name, (x, y), ha="center", va="center", fontsize=8 if big else 6, zorder=3)
    summary = automaton.summary()
    states, modes = mode_count(summary)
    ax.set_title(f"G_MAM: {len(automaton.arms)} arms, k={automaton.k} - {states} states, {modes} modes "
                 f"(+{summary['edges']['handoff_regrasp']} handoff regrasps)\n"
                 "dashed: move (SIG_s), solid: handoff transfer, dotted: handoff-handoff; "
                 "each stable state has regrasp+transfer self-edges")
    ax.set_aspect("equal")
    ax.axis("off")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def fig7_counts(max_n: int = 8, ks: tuple[int, ...] = (1, 2, 3)) -> dict:
    """Mode counts (states + edges, paper convention) of the reduced and exhaustive graphs."""
    exhaustive = {n: sum(mode_count(build_exhaustive(generic_arms(n)).summary())) for n in range(1, max_n + 1)}
    reduced = {k: {n: sum(mode_count(build_automaton(generic_arms(n), k).summary()))
                   for n in range(k, max_n + 1)} for k in ks}
    return {"exhaustive": exhaustive, "reduced": reduced}


def plot_fig7(path: str | Path, max_n: int = 7) -> dict:
    counts = fig7_counts(max_n)
    fig, ax = plt.subplots(figsize=(7, 5))
    ex = counts["exhaustive"]
    ax.semilogy(list(ex), list(ex.values()), "k-o", label="exhaustive (all arm subsets)")
    for k, series in counts["reduced"].items():
        ax.semilogy(list(series), list(series.values()), "--s", label=f"G_MAM upper bound, k={k}")
    ax.set_xlabel("number of arms n")
    ax.set_ylabel("modes (states + edges)")
    ax.set_title("Fig. 7: reduced representation vs exhaustive")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return counts
