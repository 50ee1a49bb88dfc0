"""G_MAM, the multi-arm manipulation graph (Section III, Algorithm 1).

States are the C(n, k) stable-grasp states (one per k-arm set) plus a handoff state per SIG_h
edge.  Edges are undirected modes of six types:

=================  ==========================================  ==================
type               between                                     acting arms
=================  ==========================================  ==================
regrasp            a stable state and itself (ALL_MOVE)         none (all move)
transfer           a stable state and itself (TRANS)            the state's set
move               two stable states, per SIG_s edge            none (all move)
handoff_transfer   a stable state and each of its handoffs      the stable set
handoff_handoff    two handoffs sharing a k-arm set             the shared set
handoff_regrasp    a handoff and itself, once per held set      the set that holds
=================  ==========================================  ==================

The exhaustive representation (for Fig. 7) lets every non-empty arm subset grasp, with
complete SIGs; it has the same edge types.
"""
from __future__ import annotations

from dataclasses import dataclass
from itertools import combinations
from math import comb
from typing import Iterable, Sequence

import networkx as nx

from .cell.model import ArmSet, SigEdge, format_arm_set
from .cell.params import ParameterError

STABLE, HANDOFF = "stable", "handoff"
EDGE_TYPES = ("regrasp", "transfer", "move", "handoff_transfer", "handoff_handoff", "handoff_regrasp")
# The paper's mode counts ("21 states and 117 edges" for n=6, k=1) leave these out.
PAPER_EXCLUDED_TYPES = ("handoff_regrasp",)
# The largest graph built (about 5 s): beyond it, complete-SIG graphs are only counted, by
# the closed forms, which agree with the built graphs (test/cli/test_automaton.py)
BUILD_LIMIT = 500_000


@dataclass(frozen=True)
class State:
    name: str
    kind: str  # STABLE | HANDOFF
    arm_sets: tuple[ArmSet, ...]  # one set (stable) or two (handoff)

    @property
    def arms(self) -> tuple[str, ...]:
        seen: dict[str, None] = {}
        for s in self.arm_sets:
            seen.update(dict.fromkeys(s))
        return tuple(seen)


@dataclass(frozen=True)
class Edge:
    source: int
    target: int
    type: str
    acting_arms: tuple[str, ...]


def stable_name(arm_set: ArmSet) -> str:
    return format_arm_set(arm_set)


def handoff_name(u: ArmSet, v: ArmSet) -> str:
    return f"{format_arm_set(u)}|{format_arm_set(v)}"


class Automaton:
    """G_MAM as lists of states and edges, plus a networkx MultiGraph view."""

    def __init__(self, arms: Sequence[str], k: int, states: list[State], edges: list[Edge],
                 exhaustive: bool = False):
        self.arms, self.k, self.exhaustive = tuple(arms), k, exhaustive
        self.states, self.edges = states, edges
        self._index = {s.name: i for i, s in enumerate(states)}
        graph = nx.MultiGraph()
        for i, s in enumerate(states):
            graph.add_node(i, name=s.name, kind=s.kind, arm_sets=s.arm_sets)
        for e in edges:
            graph.add_edge(e.source, e.target, type=e.type, acting_arms=e.acting_arms)
        self.graph = graph

    def index(self, name: str) -> int:
        return self._index[name]

    def state(self, name: str) -> State:
        return self.states[self._index[name]]

    @property
    def stable_states(self) -> list[State]:
        return [s for s in self.states if s.kind == STABLE]

    @property
    def handoff_states(self) -> list[State]:
        return [s for s in self.states if s.kind == HANDOFF]

    def edges_of(self, index: int) -> list[Edge]:
        """Edges incident to a state (self-edges once)."""
        return [e for e in self.edges if index in (e.source, e.target)]

    def difference(self, other: "Automaton") -> str | None:
        """What makes ``other`` a different G_MAM (arms, k, states or edges), None if none does.
        States and edges are compared by name, in any order."""
        if self.arms != other.arms:
            return f"arms {', '.join(other.arms)} instead of {', '.join(self.arms)}"
        if self.k != other.k:
            return f"k = {other.k} instead of {self.k}"

        def edges(a: "Automaton") -> list[tuple]:
            return sorted((e.type, *sorted((a.states[e.source].name, a.states[e.target].name)), e.acting_arms)
                          for e in a.edges)

        if sorted(st.name for st in self.states) != sorted(st.name for st in other.states) or \
                edges(self) != edges(other):
            mine, theirs = self.summary(), other.summary()
            return (f"{theirs['stable_states']} stable + {theirs['handoff_states']} handoff states and "
                    f"{theirs['total_edges']} edges instead of {mine['stable_states']} + "
                    f"{mine['handoff_states']} "
                    f"and {mine['total_edges']} (other SIGs)")
        return None

    def edge_counts(self) -> dict[str, int]:
        counts = dict.fromkeys(EDGE_TYPES, 0)
        for e in self.edges:
            counts[e.type] += 1
        return counts

    def summary(self) -> dict:
        counts = self.edge_counts()
        return {
            "arms": list(self.arms),
            "k": self.k,
            "stable_states": len(self.stable_states),
            "handoff_states": len(self.handoff_states),
            "edges": counts,
            "total_edges": sum(counts.values()),
        }


def _build(arms: tuple[str, ...], k: int, sets: list[ArmSet], sig_s: Iterable[SigEdge] | None,
           sig_h: Iterable[SigEdge] | None, exhaustive: bool) -> Automaton:
    states = [State(stable_name(s), STABLE, (s,)) for s in sets]
    index = {s: i for i, s in enumerate(sets)}
    edges: list[Edge] = []
    # Lines 2-4: ALL_MOVE and TRANS self-edges of every stable state.
    for i, s in enumerate(sets):
        edges.append(Edge(i, i, "regrasp", ()))
        edges.append(Edge(i, i, "transfer", s))
    all_pairs = list(combinations(sets, 2)) if sig_s is None or sig_h is None else []  # (listed: not needed)
    s_pairs = all_pairs if sig_s is None else list(sig_s)
    h_pairs = all_pairs if sig_h is None else list(sig_h)
    # Lines 5-7: move edges per SIG_s edge.
    for u, v in s_pairs:
        edges.append(Edge(index[u], index[v], "move", ()))
    # Lines 8-14: a handoff per SIG_h edge, connected to both stable states, two self-edges.
    handoffs: list[tuple[int, ArmSet, ArmSet]] = []
    for u, v in h_pairs:
        h = len(states)
        states.append(State(handoff_name(u, v), HANDOFF, (u, v)))
        handoffs.append((h, u, v))
        edges.append(Edge(index[v], h, "handoff_transfer", v))
        edges.append(Edge(index[u], h, "handoff_transfer", u))
        edges.append(Edge(h, h, "handoff_regrasp", v))
        edges.append(Edge(h, h, "handoff_regrasp", u))
    # Lines 15-18: handoffs sharing a k-arm set; the shared set carries the object between them.
    # Grouping handoffs by set visits only the sharing pairs (two handoffs share at most one set).
    by_set: dict[ArmSet, list[int]] = {}
    for h, u, v in handoffs:
        by_set.setdefault(u, []).append(h)
        by_set.setdefault(v, []).append(h)
    shared_pairs = sorted((a, b, s) for s, hs in by_set.items() for a, b in combinations(hs, 2))
    edges.extend(Edge(a, b, "handoff_handoff", s) for a, b, s in shared_pairs)
    return Automaton(arms, k, states, edges, exhaustive)


def build_automaton(arms: Sequence[str], k: int, sig_s: Iterable[SigEdge] | None = None,
                    sig_h: Iterable[SigEdge] | None = None) -> Automaton:
    """Algorithm 1: GENERATE_AUTOMATON(n, k, SIG_s, SIG_h).  ``None`` SIG = complete graph.
    A graph of more than BUILD_LIMIT edges is refused: ParameterError naming ``k`` or the
    complete SIG that makes it so."""
    arms = tuple(arms)
    if not 1 <= k <= len(arms):
        raise ValueError(f"k must be in [1, {len(arms)}], got {k}")
    _check_size(len(arms), k, sig_s, sig_h)
    return _build(arms, k, list(combinations(arms, k)), sig_s, sig_h, exhaustive=False)


def build_exhaustive(arms: Sequence[str]) -> Automaton:
    """Every non-empty arm subset may grasp; complete SIGs (the comparison of Fig. 7)."""
    arms = tuple(arms)
    sets = [s for r in range(1, len(arms) + 1) for s in combinations(arms, r)]
    return _build(arms, 0, sets, None, None, exhaustive=True)


def generic_arms(n: int) -> tuple[str, ...]:
    return tuple(f"arm{i}" for i in range(1, n + 1))


# ---- closed forms (complete SIGs) ----------------------------------------------------------

def closed_form_counts(h: int) -> dict:
    """State and edge counts of the unpruned graph over ``h`` grasping sets (h = C(n, k))."""
    pairs = comb(h, 2)
    edges = {
        "regrasp": h,
        "transfer": h,
        "move": pairs,
        "handoff_transfer": 2 * pairs,
        "handoff_handoff": pairs * (h - 2) if h >= 2 else 0,
        "handoff_regrasp": 2 * pairs,
    }
    return {"stable_states": h, "handoff_states": pairs, "edges": edges, "total_edges": sum(edges.values())}


def edge_bound(h: int, sig_s_complete: bool = True, sig_h_complete: bool = True) -> int:
    """The edges of G_MAM over ``h`` arm sets that no listed SIG bounds: two self-edges per
    stable state, and everything a complete (not given) SIG brings; a listed SIG adds only
    the edges it lists.  With both complete, the closed form's total."""
    e = closed_form_counts(h)["edges"]
    return e["regrasp"] + e["transfer"] + (e["move"] if sig_s_complete else 0) + \
        (e["handoff_transfer"] + e["handoff_handoff"] + e["handoff_regrasp"] if sig_h_complete else 0)


def _check_size(n: int, k: int, sig_s: Iterable[SigEdge] | None, sig_h: Iterable[SigEdge] | None) -> None:
    """Refuse, naming what to change, a graph too large to build (a cell file of 20 arms with
    k = 10 and no SIGs ran graph_node out of memory): ``k`` when the arm sets alone are too
    many, else the complete (not given) SIG that makes it so."""
    sets = comb(n, k)
    if edge_bound(sets, False, False) > BUILD_LIMIT:
        raise ParameterError("k", k, f"C({n}, {k}) = {sets:,} arm sets: G_MAM would have more than "
                                     f"{BUILD_LIMIT:,} edges")
    edges = edge_bound(sets, sig_s is None, sig_h is None)
    if edges <= BUILD_LIMIT:
        return
    # the SIG left out; of two, the one whose part alone is too large
    sig_h_too_large = sig_h is None and edge_bound(sets, False, True) > BUILD_LIMIT
    name = "sig_h" if sig_s is not None or sig_h_too_large else "sig_s"
    raise ParameterError(name, None, f"not given, so complete: over the C({n}, {k}) = {sets:,} arm "
                                     f"sets G_MAM would have up to {edges:,} edges, more than "
                                     f"{BUILD_LIMIT:,}; list the edges the cell's geometry realises")


def mode_count(summary: dict, paper_convention: bool = True) -> tuple[int, int]:
    """(states, edges) as the paper counts them: all edge types except handoff_regrasp."""
    edges = summary["total_edges"]
    if paper_convention:
        edges -= sum(summary["edges"][t] for t in PAPER_EXCLUDED_TYPES)
    return summary["stable_states"] + summary["handoff_states"], edges
