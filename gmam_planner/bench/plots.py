"""Figures: the automaton drawn as a graph, and Fig. 7 (reduced vs exhaustive mode counts)."""
from __future__ import annotations

import math
from math import comb
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from ..automaton import STABLE, Automaton, closed_form_counts, mode_count  # noqa: E402
from ..util.files import replace_atomically  # noqa: E402

_EDGE_STYLE = {
    "move": dict(color="tab:blue", style="dashed"),
    "handoff_transfer": dict(color="black", style="solid"),
    "handoff_handoff": dict(color="tab:green", style="dotted"),
}


def _spread(angles: list[float], gap: float = 0.35, tries: int = 200) -> list[float]:
    """``angles`` moved on (by ``gap``) until each is ``gap`` from those before it; where that
    fails (more than 2 pi / gap of them, or no free place within ``tries`` steps), all evenly
    spaced in the order of their own angles."""
    taken: list[float] = []
    for angle in angles:
        for _ in range(tries):
            if all(abs(math.remainder(angle - t, 2 * math.pi)) >= gap for t in taken):
                taken.append(angle)
                break
            angle += gap
        else:
            order = sorted(range(len(angles)), key=lambda j: angles[j] % (2 * math.pi))
            out = [0.0] * len(angles)
            for rank, j in enumerate(order):
                out[j] = angles[order[0]] + 2 * math.pi * rank / len(angles)
            return out
    return taken


def plot_automaton(automaton: Automaton, path: str | Path) -> None:
    """Stable states on a circle, each handoff between its two stable states (like Fig. 6)."""
    stable = [i for i, s in enumerate(automaton.states) if s.kind == STABLE]
    pos: dict[int, tuple[float, float]] = {}
    for j, i in enumerate(stable):
        a = 2 * math.pi * j / max(1, len(stable)) + math.pi / 2
        pos[i] = (math.cos(a), math.sin(a))
    set_index = {automaton.states[i].arm_sets[0]: i for i in stable}
    # Handoffs on an inner circle, each towards its two stable states, so no two of them
    # overlap (two opposite pairs would share the centre otherwise).
    handoffs = [i for i, s in enumerate(automaton.states) if s.kind != STABLE]
    natural = []
    for i in handoffs:
        (x1, y1), (x2, y2) = (pos[set_index[a]] for a in automaton.states[i].arm_sets)
        sx, sy = x1 + x2, y1 + y2
        natural.append(math.atan2(sy, sx) if math.hypot(sx, sy) > 1e-6 else math.atan2(y1, x1) + math.pi / 2)
    for i, angle in zip(handoffs, _spread(natural)):
        pos[i] = (0.5 * math.cos(angle), 0.5 * math.sin(angle))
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
    ax.set_title(f"G_MAM: {len(automaton.arms)} arms, k={automaton.k}: {states} states, {modes} modes "
                 f"(+{summary['edges']['handoff_regrasp']} handoff regrasps)\n"
                 "dashed: move (SIG_s)   solid: handoff transfer   dotted: handoff-handoff\n"
                 "(each stable state also has regrasp and transfer self-edges)", fontsize=10)
    ax.set_aspect("equal")
    ax.axis("off")
    fig.tight_layout()
    replace_atomically(path, lambda tmp: fig.savefig(tmp, dpi=110))
    plt.close(fig)


def _modes(h: int) -> int:
    counts = closed_form_counts(h)
    return sum(mode_count(counts))


def fig7_counts(max_n: int = 8, ks: tuple[int, ...] = (1, 2, 3)) -> dict:
    """Mode counts (states + edges, paper convention) of the reduced (complete SIGs, the upper
    bound) and exhaustive graphs, from the closed forms that test_automaton checks against
    the constructed graphs."""
    exhaustive = {n: _modes(2 ** n - 1) for n in range(1, max_n + 1)}
    reduced = {k: {n: _modes(comb(n, k)) for n in range(k, max_n + 1)} for k in ks}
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
    replace_atomically(path, lambda tmp: fig.savefig(tmp, dpi=110))
    plt.close(fig)
    return counts
