"""The benchmark's report: ``summary.md`` laid out like Fig. 12 of the paper, with the paper's
numbers beside ours, and the plots (search time, path duration, success over the time budget,
path time by transition kind), from a results document of :func:`gmam_planner.bench.run_bench`."""
from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Sequence

from ..cell.model import CHECK_RESOLUTION
from ..trajectory.profile import profile_markdown
from ..util.files import replace_atomically

if TYPE_CHECKING:
    from matplotlib.figure import Figure

METHOD_LABELS = {"gmam": "G_MAM search", "random_mmp": "Random-MMP",
                 "random_mmp_roadmap": "Random-MMP over G_MAM's roadmaps",
                 "random_mmp_online": "Random-MMP, transitions sampled online"}
PLOT_LABELS = {**METHOD_LABELS, "random_mmp_roadmap": "Random-MMP\n(G_MAM's roadmaps)",
               "random_mmp_online": "Random-MMP\n(online samples)"}  # fits a tick

# Fig. 12 of the paper (350+ experiments per environment, 15 min timeout).
PAPER_FIG12 = {
    "shelves": {
        "gmam": {"mean_search_time": 7.41, "mean_expansions": 31.12, "mean_path_duration": 11.95,
                 "mean_transitions": 4.39, "timeout_rate": 0.0},
        "random_mmp": {"mean_search_time": 13.31, "mean_expansions": 38.78, "mean_path_duration": 50.75,
                       "mean_transitions": 10.00, "timeout_rate": 0.0},
    },
    "table": {
        "gmam": {"mean_search_time": 321.45, "mean_expansions": 142.43, "mean_path_duration": 17.08,
                 "mean_transitions": 5.70, "timeout_rate": 0.0982},
        "random_mmp": {"mean_search_time": 379.44, "mean_expansions": 271.45, "mean_path_duration": 75.09,
                       "mean_transitions": 14.28, "timeout_rate": 0.0172},
    },
}
PAPER_TIMEOUT = 900.0  # s


def _fmt(v, unit: str = "", pct: bool = False) -> str:
    if v is None:
        return "n/a"
    if pct:
        return f"{100 * v:.2f}%"
    return f"{v:.2f}{unit}"


def _budget_note(meta: dict) -> str:
    """What G_MAM did after its first plan."""
    if "gmam" not in meta["methods"]:
        return ""
    budget = meta.get("planning_time", 0.0)
    pool = meta.get("child_candidates", 1)
    children = (f" For every child it samples, G_MAM resolves {pool} candidates and keeps the one of least "
                f"lower-bound cost (`planner.child_candidates`; not in the paper).") if pool > 1 else ""
    if not budget:
        return " G_MAM returns its first plan, as the paper's Alg. 2 does (planning time 0)." + children
    return (f" G_MAM searches on after its first plan for better ones until {budget:g} s after the request, "
            f"or until no cheaper plan can exist (planning time {budget:g} s; not in the paper). "
            f"Random-MMP returns its first plan." + children)


def _overlap_note(meta: dict) -> str:
    if not meta.get("overlap_motions"):
        return ""
    return (" Every method's plans are executed with overlapping arm motions (`planner.overlap_motions`; "
            "not in the paper): the path durations are those of the overlapped trajectories.")


def _clearance_note(meta: dict) -> str:
    note = ""
    if meta.get("clearance"):
        note += (f" The arms, and the carried object but above a top face, keep "
                 f"{meta['clearance'] * 1000:g} mm "
                 "from every obstacle box (`collision.clearance`; not in the paper), and the random queries "
                 "are "
                 "those of that cell.")
    if meta.get("arm_clearance"):
        note += (f" The arms keep {meta['arm_clearance'] * 1000:g} mm from each other, but the hands of two "
                 f"arms "
                 "holding the object together, and from the robots' bodies, and the carried object keeps it "
                 "from "
                 "the robots' bodies and the arms that do not hold it (`collision.arm_clearance`; not in "
                 "the paper).")
    return note


def _paper_method(m: str, methods: Sequence[str]) -> str:
    """Which of the paper's columns goes beside method ``m``: its own, or, for the online
    Random-MMP when the run has no ``random_mmp``, the paper's Random-MMP."""
    return "random_mmp" if m == "random_mmp_online" and "random_mmp" not in methods else m


def summary_markdown(doc: dict, plots: Sequence[str] = ()) -> str:
    meta, summary = doc["meta"], doc["summary"]
    methods = meta["methods"]
    cell = meta["cell"]
    paper = PAPER_FIG12.get(str(cell).lower())
    paper_of = {m: _paper_method(m, methods) for m in methods}
    env = str(cell).capitalize()
    head = ["Method"]
    for m in methods:
        head.append(f"{METHOD_LABELS[m]} (ours)")
        if paper and paper_of[m] in paper:
            head.append(f"{METHOD_LABELS[paper_of[m]]} (paper, {env})")
    rows = [("Search Time(s)", "mean_search_time", "s", False),
            ("Expansions", "mean_expansions", "", False),
            ("Path Quality(s)", "mean_path_duration", "s", False),
            ("Transitions", "mean_transitions", "", False),
            ("Timeouts(%)", "timeout_rate", "", True)]
    lines = [f"# Benchmark: cell '{cell}'", "",
             f"{meta['queries']} random queries (seed {meta['seed']}), time limit {meta['timeout']:g} s per "
             f"query, "
             f"methods {', '.join(methods)}, "
             + ("through the ROS service" if meta.get("via_service")
                else f"{meta['jobs']} Dask worker(s) at {meta['dask']['scheduler']}" if meta.get("dask")
                else f"{meta['jobs']} worker process(es)") + ".",
             "", "Laid out like Fig. 12 of Dobson & Bekris (IROS 2015). As in the paper, the means are over "
                 "the "
             "queries solved by all methods; the timeout rate is over all queries."
             + _budget_note(meta) + _overlap_note(meta) + _clearance_note(meta), "",
             f"Queries solved by all methods: {summary[methods[0]]['solved_by_all']} of {meta['queries']}.",
             "",
             "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    any_method = summary[methods[0]]
    for label, key, unit, pct in rows:
        cells = [label]
        for m in methods:
            cells.append(_fmt(summary[m][key], unit, pct))
            if paper and paper_of[m] in paper:
                cells.append(_fmt(paper[paper_of[m]][key], unit, pct))
        lines.append("| " + " | ".join(cells) + " |")
    lines += ["", "Also measured (not in Fig. 12):", "",
              "| | " + " | ".join(METHOD_LABELS[m] for m in methods) + " |", "|---|" + "---|" * len(methods)]
    extra = [("Median search time (s)", lambda s: _fmt(s["median_search_time"], "s")),
             ("Success rate (all queries)", lambda s: _fmt(s["success_rate"], pct=True)),
             ("Solved / timeouts / queries", lambda s: f"{s['solved']} / {s['timeouts']} / {s['queries']}")]
    if any("mean_found_path_duration" in summary[m] for m in methods):
        extra.append(("Path before mode-level shortcutting (s)",
                      lambda s: _fmt(s.get("mean_found_path_duration"), "s")))
        extra.append(("Transitions before mode-level shortcutting",
                      lambda s: _fmt(s.get("mean_found_transitions"))))
    if any("median_first_plan_time" in summary[m] for m in methods):
        extra.append(("Median time to the first plan (s)", lambda s: _fmt(s.get("median_first_plan_time"),
                                                                          "s")))
        extra.append(("First plan's path, as found (s)", lambda s: _fmt(s.get("mean_first_path_duration"),
                                                                        "s")))
        extra.append(("Better plans found after the first", lambda s: _fmt(s.get("mean_improvements"))))
    if any("checked_plans" in summary[m] for m in methods):
        res = meta.get("check_resolution", CHECK_RESOLUTION)  # older runs checked at the default
        extra.append((f"Solved plans failing `gmam check` ({res:g} rad)",
                      lambda s: f"{s.get('check_failures', 0)} of {s.get('checked_plans', 0)}"))
    if "mean_service_overhead" in any_method:
        extra.append(("Mean service overhead (s)", lambda s: _fmt(s.get("mean_service_overhead"), "s")))
    for label, f in extra:
        lines.append(f"| {label} | " + " | ".join(f(summary[m]) for m in methods) + " |")
    if paper:
        lines += ["",
                  f"The paper's numbers are for 350+ experiments with a {PAPER_TIMEOUT / 60:g} min timeout; "
                      f"path quality is the duration of the solution path."]
    lines += profile_markdown(summary, methods, METHOD_LABELS, overlapped=bool(meta.get("overlap_motions")))
    lines += _unsolved_markdown(doc["rows"], methods)
    if meta.get("anytime"):
        lines += _anytime_markdown(doc["rows"], methods, float(meta["planning_time"]))
    if plots:
        lines += ["", "## Plots", ""] + [f"![{p}]({p})" for p in plots]
    v, mc = meta["versions"], meta["machine"]
    lines += ["", "## Provenance", "",
              f"- command: `{meta['command']}`",
              f"- cell file sha256 `{meta['params_sha256']}`, cell digest `{meta['cell_digest']}`",
              "- versions: " + ", ".join(f"{k} {val}" for k, val in v.items()),
              f"- machine: {mc['cpu_model']}, {mc['cores']} cores, "
              + (f"{mc['memory_bytes'] / 2 ** 30:.1f} GiB" if mc.get("memory_bytes") else "memory unknown")
              + f", {mc['platform']}",
              f"- wall time {meta['wall_time']:.1f} s, started {meta['started']}", ""]
    return "\n".join(lines)


def _unsolved_markdown(rows: list[dict], methods: Sequence[str]) -> list[str]:
    """The rows no plan came back for, with the planner's own words for why (its status and
    message: what an exhausted search tried, where a timeout stopped)."""
    failed = sorted((r for r in rows if not r["success"]), key=lambda r: (r["query"],
                                                                          methods.index(r["method"])))
    lines = ["", "## Queries not solved", ""]
    if not failed:
        return lines + ["Every method solved every query."]
    lines += ["| Query | Method | Status | Message |", "|---|---|---|---|"]
    for r in failed:
        message = str(r.get("message", "")).replace("|", "\\|").replace("\n", " ")
        lines.append(f"| {r['query']} | {METHOD_LABELS[r['method']]} | {r['status']} | {message} |")
    return lines


ANYTIME_FROM = 0.5  # s: the dominance check starts here (no method has a plan much sooner)


def _anytime_markdown(rows: list[dict], methods: Sequence[str], horizon: float) -> list[str]:
    """The best plan so far against time, at a few times, and whether G_MAM's curve dominates."""
    from .anytime import curves, dominance
    marks = [t for t in (0.5, 1.0, 2.0, 5.0, 10.0, 20.0) if t < horizon] + [horizon]
    c = curves(rows, methods, horizon, points=2)
    lines = ["", "## Anytime: the best plan so far", "",
             f"Every method searched each query for {horizon:g} s (`--anytime`); fraction of queries "
             "solved / mean best path over the queries every method has solved by then.", "",
             "| t (s) | " + " | ".join(METHOD_LABELS[m] for m in methods) + " |",
             "|---|" + "---|" * len(methods)]
    for t in marks:
        c = curves(rows, methods, t, points=2)  # its last point is t
        cells = [f"{100 * c.solved[m][-1]:.0f}% / {_fmt(c.mean_best[m][-1], 's')}" for m in methods]
        lines.append(f"| {t:g} | " + " | ".join(cells) + " |")
    if "gmam" in methods:
        for other in (m for m in methods if m != "gmam"):
            d = dominance(rows, "gmam", other, ANYTIME_FROM, horizon)
            verdict = ("holds" if d["holds"] else
                       f"does not hold: at {d['first_violation']:.2f} s, {d['reason']}")
            lines += ["",
                      f"G_MAM's curve dominates {METHOD_LABELS[other]}'s on [{ANYTIME_FROM:g}, {horizon:g}] "
                      f"s "
                          f"(at least as many solved, a mean best path no longer): {verdict}."]
    return lines


def success_curve(rows: list[dict], method: str, timeout: float, points: int = 200) -> tuple[list[float],
                                                                                             list[float]]:
    """Fraction of the method's queries solved within t, for t in [0, timeout]."""
    mine = [r for r in rows if r["method"] == method]
    times = sorted(r["search_time"] for r in mine if r["success"])
    ts = [timeout * i / (points - 1) for i in range(points)]
    n = len(mine) or 1
    import bisect
    return ts, [bisect.bisect_right(times, t) / n for t in ts]


def write_plots(doc: dict, out: Path) -> list[Path]:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    meta, rows = doc["meta"], doc["rows"]
    methods, timeout = meta["methods"], meta["timeout"]
    labels = [PLOT_LABELS[m] for m in methods]
    written = []

    def save(fig: Figure, name: str) -> None:
        path = out / name
        try:
            replace_atomically(path, lambda tmp: fig.savefig(tmp, dpi=110, bbox_inches="tight"))
        finally:
            plt.close(fig)
        written.append(path)

    def box(key: str, ylabel: str, title: str, name: str) -> None:
        data = [[r[key] for r in rows if r["method"] == m and r["success"]] for m in methods]
        fig, ax = plt.subplots(figsize=(5.5, 4))
        if any(data):
            ax.boxplot([d if d else [float("nan")] for d in data], showmeans=True)
            ax.set_xticks(range(1, len(methods) + 1), [f"{lab}\n(n={len(d)})" for lab, d in zip(labels,
                                                                                                data)])
        else:
            ax.text(0.5, 0.5, "no solved queries", ha="center", va="center", transform=ax.transAxes)
            ax.set_xticks([])
        ax.set_ylabel(ylabel)
        ax.set_title(title)
        ax.grid(axis="y", alpha=0.3)
        save(fig, name)

    box("search_time", "search time (s)", f"Search time, solved queries ({meta['cell']})", "search_time.png")
    box("path_duration", "path duration (s)", f"Path quality, solved queries ({meta['cell']})",
        "path_duration.png")
    fig, ax = plt.subplots(figsize=(5.5, 4))
    for m, lab in zip(methods, labels):
        ts, frac = success_curve(rows, m, timeout)
        ax.step(ts, frac, where="post", label=lab)
    ax.set_xlim(0, timeout)
    ax.set_ylim(0, 1.02)
    ax.set_xlabel("time budget t (s)")
    ax.set_ylabel("fraction of queries solved within t")
    ax.set_title(f"Success rate over time budget ({meta['cell']}, {meta['queries']} queries)")
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right")
    save(fig, "success_over_time.png")
    if meta.get("anytime"):
        save(_anytime_figure(rows, methods, labels, float(meta["planning_time"]), meta), "anytime.png")
    profiled = [m for m in methods if doc["summary"].get(m, {}).get("mean_stages")]
    if profiled:
        fig, ax = plt.subplots(figsize=(5.5, 4))
        kinds = list(dict.fromkeys(k for m in profiled for k in doc["summary"][m]["mean_stages"]))
        bottom = [0.0] * len(profiled)
        for k in kinds:
            heights = [doc["summary"][m]["mean_stages"].get(k, {"seconds": 0.0})["seconds"] for m in profiled]
            ax.bar(range(len(profiled)), heights, bottom=bottom, label=k)
            bottom = [b + h for b, h in zip(bottom, heights)]
        ax.set_xticks(range(len(profiled)), [PLOT_LABELS[m] for m in profiled])
        ax.set_ylabel("mean seconds per plan")
        ax.set_title(f"Path duration by transition kind ({meta['cell']}, solved by all)")
        ax.grid(axis="y", alpha=0.3)
        ax.legend(loc="upper left")
        save(fig, "path_profile.png")
    return written


def _anytime_figure(rows: list[dict], methods: Sequence[str], labels: Sequence[str], horizon: float,
                    meta: dict) -> Figure:
    import matplotlib.pyplot as plt

    from .anytime import curves
    c = curves(rows, methods, horizon)
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(6, 6.5), sharex=True)
    for m, lab in zip(methods, labels):
        top.step(c.times, c.solved[m], where="post", label=lab.replace("\n", " "))
        bottom.step(c.times, [float("nan") if v is None else v for v in c.mean_best[m]], where="post",
                    label=lab.replace("\n", " "))
    top.set_ylim(0, 1.02)
    top.set_ylabel("fraction solved")
    top.set_title(f"Anytime ({meta['cell']}, {meta['queries']} queries, budget {horizon:g} s)")
    bottom.set_ylabel("mean best path (s)\nqueries all have solved")
    bottom.set_xlabel("time since the request (s)")
    for ax in (top, bottom):
        ax.set_xlim(0, horizon)
        ax.grid(alpha=0.3)
    top.legend(loc="lower right")
    fig.tight_layout()
    return fig


__all__ = ["METHOD_LABELS", "PAPER_FIG12", "PAPER_TIMEOUT", "PLOT_LABELS", "success_curve",
           "summary_markdown",
           "write_plots"]
