"""Search nodes and their children along G_MAM edges: shared by G_MAM's search and Random-MMP.

A :class:`~.nodes.Node` is one discrete problem configuration (Fig. 9's small disks): an
automaton state, the object pose (a precomputed stable pose or handoff, or the query's
start/goal pose), every arm's configuration (home, or an IK grasp solution) and which arms
hold the object with which grasp.  Nodes are keyed by all of that, so equal configurations are
the same node.  Two pseudo-states frame a query: ``start`` (object resting at the start pose,
every arm home, nobody holding) and ``goal`` (object resting at the goal, released, every arm
home again).

Invariant: an arm that does not hold the object is at its home configuration.  Releasing
arms therefore retreat home, and grasping arms come from home.

Children of a node, per incident automaton edge (the "transition configurations"):

===================  ============================================================================
edge                 child
===================  ============================================================================
start -> U           the arms of U grasp the object at the start pose (IK online)
transfer (U)         U carries the object to another stable pose (or the goal) with its grasp
regrasp (U)          U releases and grasps the resting object again with another grasp
move (U - V)         U releases and retreats home, V grasps the resting object
handoff_transfer     U -> h(U,V): U carries the object to a handoff pose, V approaches its grasp;
                     h(U,V) -> K (K in {U, V}): the other set releases, K carries it to a stable pose
handoff_regrasp      the set that does not keep holding releases and grasps again (another grasp)
handoff_handoff      h(U,V) -> h(V,W): U releases, V carries the object to h(V,W)'s pose, W grasps
U -> goal            object at the goal: U releases and retreats home
===================  ============================================================================

An :class:`Expander` is composed of the query's collaborators: ``poses`` (:mod:`.poses`),
``lines`` (the Cartesian lines, :mod:`.cartesian`), ``grasps`` (grasp configurations and IK,
:mod:`.grasps`) and ``find`` (Find_Path, each transition's motion checked online,
:mod:`.find_path`).  :meth:`Expander.children` samples a bounded number of new (never tried
from that node) candidates per edge with the seeded generator, so repeated expansions of a
node discover new children.

Limitation: a transfer by k > 1 arms needs a closed-chain coordinated motion that decoupled
per-arm roadmaps cannot give; such transfers fail (no path).  k = 1 is fully supported.
"""
from __future__ import annotations

import itertools
from typing import Iterable

import numpy as np

from ..automaton import STABLE, Edge, State, stable_name
from ..cell.geometry import Pose
from ..cell.model import ArmSet
from ..motion.interface import MotionPlanner
from ..preprocessing.artifacts import Handoff
from .cartesian import CartesianLines
from .context import QueryContext
from .find_path import FindPath
from .grasps import GraspSolver
from .keys import GOAL_POSE, START_POSE, HandoffKey, PoseKey, config_key
from .nodes import GOAL, START, Candidate, HeldIK, Node, ReceivingGrasps
from .poses import Poses


class Expander:
    """Children of search nodes for one query on one workcell (ROS-free)."""

    poses_class = Poses  # where the object can be (Random-MMP online samples its own)

    def __init__(self, ctx: QueryContext, motion: MotionPlanner, fallback: MotionPlanner | None = None):
        self.ctx = ctx
        self.poses = self.poses_class(ctx)
        self.lines = CartesianLines(ctx)
        self.grasps = GraspSolver(ctx, self.poses, self.lines)
        self.find = FindPath(ctx, self.poses, self.lines, motion, fallback)
        self.per_edge = ctx.settings.per_edge
        self.nodes: dict[tuple, Node] = {}
        self._serial = itertools.count()

    # ---- nodes ---------------------------------------------------------------------------

    def node(self, state: str, pose_key: PoseKey, configs: dict[str, np.ndarray], holding: dict[str,
                                                                                                int]) -> Node:
        arms = self.ctx.arms
        if state == GOAL:
            pose_key = GOAL_POSE if pose_key in self.poses.goal_keys else pose_key
        key = (state, pose_key, tuple(sorted(holding.items())), tuple(config_key(configs[a]) for a in arms))
        n = self.nodes.get(key)
        if n is None:
            n = Node(key, state, pose_key, {a: np.asarray(configs[a], float) for a in arms},
                     dict(holding), next(self._serial))
            self.nodes[key] = n
        return n

    def start_node(self) -> Node:
        """Every arm at home, the object resting at the start (START); or, when an arm holds
        it there (``query.held``), that arm's stable state at the start pose, as after its
        approach and grasp."""
        home, held = self.ctx.home, self.ctx.query.held
        if held is None:
            n = self.node(START, START_POSE, dict(home), {})
        else:
            arm, grasp, q = held
            n = self.node(stable_name((arm,)), START_POSE, {**home, arm: np.asarray(q, float)}, {arm: grasp})
        n.cost = 0.0
        return n

    @staticmethod
    def is_goal(n: Node) -> bool:
        return n.state == GOAL

    def holding_poses(self, holding: dict[str, int]) -> dict[str, Pose]:
        return {a: self.ctx.grasp_pose[g] for a, g in holding.items()}

    # ---- candidates ----------------------------------------------------------------------

    def edges_for(self, n: Node) -> list[tuple[str, Edge | None]]:
        """(edge type, automaton edge) pairs that leave ``n``'s state, pseudo-edges included."""
        if n.state == GOAL:
            return []
        if n.state == START:
            return [("approach", None)]
        aut = self.ctx.automaton
        idx = aut.index(n.state)
        out: list[tuple[str, Edge | None]] = [(e.type, e) for e in aut.edges_of(idx)]
        if aut.states[idx].kind == STABLE and self.poses.is_goal_pose(n.pose_key):
            out.insert(0, ("release", None))
        return out

    def edge_states(self, n: Node, edge: Edge) -> tuple[State, State]:
        """(``n``'s automaton state, the state at the edge's other end)."""
        aut = self.ctx.automaton
        i = aut.index(n.state)
        return aut.states[i], aut.states[edge.target if i == edge.source else edge.source]

    def candidates(self, n: Node, edge_type: str, edge: Edge | None) -> list[Candidate]:
        """Every child candidate of ``n`` along one edge (cheap: IK is deferred), in a fixed
        order; goal-directed ones first."""
        if edge_type == "approach":
            return self._approach(n)
        if edge_type == "release":
            return [Candidate(("release",), "release", "move", tuple(n.holding), GOAL, n.pose_key, {},
                              {a: self.ctx.home[a] for a in n.holding}, "release at the goal, retreat home")]
        assert edge is not None
        state, other = self.edge_states(n, edge)
        if state.kind == STABLE:
            U = state.arm_sets[0]
            if edge_type == "transfer":
                return self._transfer(n, U, state.name)
            if edge_type == "regrasp":
                return self._regrasp(n, U, fixed=(), state_name=state.name)
            if edge_type == "move":
                return self._move(n, U, other.arm_sets[0], other.name)
            if edge_type == "handoff_transfer":
                return self._to_handoff(n, U, other)
        else:
            if edge_type == "handoff_transfer":
                K = other.arm_sets[0]
                return self._transfer(n, K, other.name, release=self.other_set(state, K))
            if edge_type == "handoff_regrasp":
                keep = tuple(edge.acting_arms)
                return self._regrasp(n, self.other_set(state, keep), fixed=keep, state_name=state.name)
            if edge_type == "handoff_handoff":
                shared = tuple(edge.acting_arms)
                return self._handoff_to_handoff(n, state, other, shared)
        return []

    @staticmethod
    def other_set(state: State, arm_set: ArmSet) -> ArmSet:
        a, b = state.arm_sets
        return b if tuple(a) == tuple(arm_set) else a

    def _approach(self, n: Node) -> list[Candidate]:
        out = []
        for s in self.ctx.automaton.stable_states:
            U = s.arm_sets[0]
            for combo in self.grasps.set_grasp_options(U, n.pose_key):
                out.append(Candidate(("approach", s.name, tuple((a, g) for a, (g, _) in combo.items())),
                                     "approach", "move", U, s.name, n.pose_key,
                                     {a: g for a, (g, _) in combo.items()},
                                     {a: q for a, (_, q) in combo.items()},
                                     f"{'+'.join(U)} approach and grasp the object at the start pose"))
        return out

    def target_poses(self, n: Node) -> list[PoseKey]:
        """Where a carry from ``n`` may take the object."""
        return self.poses.targets(n.pose_key)

    def handoffs_for(self, state: State) -> list[Handoff]:
        """The handoffs a carry may take the object to in a handoff state."""
        return self.poses.handoffs_for(state)

    def _transfer(self, n: Node, carriers: ArmSet, to_state: str, release: ArmSet = ()) -> list[Candidate]:
        """The carriers (holding already) take the object to another stable pose / the goal;
        ``release`` arms let go first (handoff -> stable)."""
        if any(a not in n.holding for a in carriers):
            return []
        out = []
        for pk in self.target_poses(n):
            targets: dict[str, np.ndarray | HeldIK] = {a: self.ctx.home[a] for a in release}
            for a in carriers:
                targets[a] = HeldIK(a, pk, n.holding[a], n.configs[a])  # resolved by IK lazily
            what = self.poses.label(pk)
            if release:
                comment = f"{'+'.join(release)} release, {'+'.join(carriers)} carry the object to {what}"
            else:
                comment = f"{'+'.join(carriers)} carry the object to {what}"
            out.append(Candidate(("transfer", to_state, pk), "transfer" if not release
                                 else "handoff_transfer",
                                 "transfer", carriers, to_state, pk, {a: n.holding[a] for a in carriers},
                                 targets,
                                 comment))
        return out

    def _regrasp(self, n: Node, regrasping: ArmSet, fixed: ArmSet, state_name: str) -> list[Candidate]:
        if any(a not in n.holding for a in (*regrasping, *fixed)) or not (fixed
                                                                          or self.poses.rests(n.pose_key)):
            return []
        out = []
        for combo in self.grasps.set_grasp_options(regrasping, n.pose_key):
            if all(config_key(q) == config_key(n.configs[a]) for a, (_, q) in combo.items()):
                continue
            if any(g in {n.holding[f] for f in fixed} for g, _ in combo.values()):
                continue
            holding = dict(n.holding)
            holding.update({a: g for a, (g, _) in combo.items()})
            out.append(Candidate(("regrasp", tuple((a, g, config_key(q)) for a, (g, q) in combo.items())),
                                 "regrasp" if not fixed else "handoff_regrasp", "regrasp",
                                 fixed if fixed else regrasping, state_name, n.pose_key, holding,
                                 {a: q for a, (_, q) in combo.items()}, regrasp_comment(regrasping, fixed)))
        return out

    def _move(self, n: Node, U: ArmSet, V: ArmSet, to_state: str) -> list[Candidate]:
        if not self.poses.rests(n.pose_key):
            return []  # U cannot let go of the object in the air
        out = []
        for combo in self.grasps.set_grasp_options(V, n.pose_key):
            targets: dict[str, np.ndarray | HeldIK] = {a: self.ctx.home[a] for a in U if a not in V}
            targets.update({a: q for a, (_, q) in combo.items()})
            out.append(Candidate(("move", to_state, tuple((a, g, config_key(q)) for a, (g,
                    q) in combo.items())),
                                 "move", "move", (), to_state, n.pose_key, {a: g for a, (g,
                                         _) in combo.items()},
                                 targets, move_comment(U, V)))
        return out

    def _to_handoff(self, n: Node, U: ArmSet, hstate: State) -> list[Candidate]:
        """U carries the object to a handoff of ``hstate``: U's arm goes to the handoff's
        configuration for it and, holding its own grasp, puts the object where that grasp
        puts it; the other set grasps it there (the precomputed grasp when U's grasp is the
        handoff's, otherwise IK over the grasp family)."""
        if len(U) != 1 or any(a not in n.holding for a in U):
            return []  # k > 1: see the module docstring
        (u,) = U
        V = self.other_set(hstate, U)
        out = []
        for h in self.handoffs_for(hstate):
            pk = HandoffKey(h.index, u, n.holding[u])
            out.append(self._handoff_candidate(h, pk, {u: (n.holding[u], Poses.handoff_config(h, u))},
                                               ReceivingGrasps(V, pk), (), "handoff_transfer", hstate.name,
                                               f"{u} carry the object to handoff {h.index}, {'+'.join(V)} "
                                               f"grasp it"))
        return out

    def _handoff_candidate(self, h: Handoff, pk: PoseKey, keep: dict, receive: ReceivingGrasps,
                           release: ArmSet,
                           edge_type: str, to_state: str, comment: str) -> Candidate:
        targets: dict[str, np.ndarray | HeldIK] = {a: self.ctx.home[a] for a in release}
        targets.update({a: q for a, (_, q) in keep.items()})
        holding = {a: g for a, (g, _) in keep.items()}
        return Candidate(("handoff", h.index), edge_type, "handoff", (*keep, *receive.arms), to_state, pk,
                         holding, targets, comment, draws=receive)

    def _handoff_to_handoff(self, n: Node, state: State, other: State, shared: ArmSet) -> list[Candidate]:
        if len(shared) != 1 or any(a not in n.holding for a in shared):
            return []
        (s_arm,) = shared
        release = self.other_set(state, shared)
        W = self.other_set(other, shared)
        out = []
        for h in self.handoffs_for(other):
            pk = HandoffKey(h.index, s_arm, n.holding[s_arm])
            out.append(self._handoff_candidate(h, pk, {s_arm: (n.holding[s_arm], Poses.handoff_config(h,
                    s_arm))},
                                               ReceivingGrasps(W, pk), release, "handoff_handoff", other.name,
                                               f"{'+'.join(release)} release, {s_arm} carry the object to "
                                               f"handoff {h.index}, {'+'.join(W)} grasp it"))
        return out

    def resolve(self, n: Node, c: Candidate) -> Node | None:
        """The child node of a candidate (IK for held grasps at new poses, the receiving
        grasps drawn), or None."""
        ctx = self.ctx
        configs = {a: ctx.home[a] for a in ctx.arms}
        configs.update({a: n.configs[a] for a in n.holding})  # holders stay unless targeted
        for a, t in c.targets.items():
            if isinstance(t, HeldIK):
                q = self.grasps.held_conf(t.arm, t.pose_key, t.grasp, t.seed)
                if q is None:
                    return None
                configs[a] = q
            else:
                configs[a] = np.asarray(t, float)
        if isinstance(c.draws, ReceivingGrasps):
            combo = self.grasps.sample_grasp_option(c.draws.arms, c.draws.pose_key)
            if combo is None:
                return None
            for b, (g, q) in combo.items():
                configs[b] = q
                c.holding[b] = g
        for a in ctx.arms:
            if a not in c.holding:
                configs[a] = ctx.home[a]
        return self.node(c.to_state, c.pose_key, configs, c.holding)

    @staticmethod
    def goal_directed(c: Candidate) -> bool:
        """A candidate that releases at the goal or takes the object to the goal pose."""
        return c.to_state == GOAL or c.pose_key == GOAL_POSE

    def ordered_candidates(self, n: Node, edge_type: str, edge: Edge | None) -> list[Candidate]:
        """Untried candidates of one edge: goal-directed ones (release at the goal, transfer to
        the goal) first, the rest shuffled with the seeded generator (with
        ``prefer_goal_grasps``, those whose grasps the goal admits before the others)."""
        cands = [c for c in self.candidates(n, edge_type, edge) if c.descriptor not in n.tried]
        first = [c for c in cands if self.goal_directed(c)]
        rest = [c for c in cands if not self.goal_directed(c)]
        rest = [rest[i] for i in self.ctx.rng.permutation(len(rest))]
        if self.grasps.prefer_goal_grasps:
            ok = [self.grasps.admits_new_grasps(n.holding, c.holding) for c in rest]
            rest = [c for c, y in zip(rest, ok) if y] + [c for c, y in zip(rest, ok) if not y]
        return first + rest

    def sample(self, n: Node, ordered: Iterable[Candidate], count: int,
               pool: int = 1) -> list[tuple[Node, Candidate]]:
        """Resolve candidates in order until ``count`` children are found; each one tried
        (IK failures included) is marked in ``n.tried``.  With ``pool`` > 1, up to ``pool`` x
        ``count`` children are resolved and the ``count`` whose transition from ``n`` has the
        least lower bound (:meth:`FindPath.lower_bound`) are kept; the others are not marked
        tried, so a later expansion of ``n`` may still draw them."""
        out: list[tuple[Node, Candidate]] = []
        for c in ordered:
            if len(out) >= count * pool:
                break
            self.ctx.deadline.check()
            n.tried.add(c.descriptor)
            child = self.resolve(n, c)
            if child is None or child is n:
                continue
            out.append((child, c))
        if len(out) > count:
            order = sorted(range(len(out)), key=lambda i: (self.find.lower_bound(n, out[i][0]), i))
            for i in order[count:]:
                n.tried.discard(out[i][1].descriptor)
            out = [out[i] for i in sorted(order[:count])]
        return out

    def children(self, n: Node, per_edge: int | None = None,
                 edges: Iterable[tuple[str, Edge | None]] | None = None) -> list[tuple[Node, Candidate]]:
        """Sample up to ``per_edge`` new children of ``n`` along every edge of its state
        (candidates already tried from ``n`` are skipped, see :meth:`ordered_candidates`)."""
        per_edge = self.per_edge if per_edge is None else per_edge
        out: list[tuple[Node, Candidate]] = []
        for edge_type, edge in (self.edges_for(n) if edges is None else edges):
            out.extend(self.sample(n, self.ordered_candidates(n, edge_type, edge), per_edge,
                                   self.ctx.settings.child_candidates))
        return out


def regrasp_comment(regrasping: ArmSet, fixed: ArmSet) -> str:
    verb = " hold it" if len(fixed) > 1 else " holds it"
    where = "while " + "+".join(fixed) + verb if fixed else "at its stable pose"
    return f"{'+'.join(regrasping)} regrasp the object {where}"


def move_comment(U: ArmSet, V: ArmSet) -> str:
    return f"{'+'.join(U)} release, {'+'.join(V)} grasp the resting object"


__all__ = ["Expander", "move_comment", "regrasp_comment"]
