"""How the cost grows with the number of arms: ``gmam bench`` runs of cells of n arms, side by side.

    python benchmarks/scaling.py RUN_DIR [RUN_DIR ...] [--out docs/bench/scaling.png]

Each RUN_DIR is a ``gmam bench --out`` folder (its results.json names the cell file, which is
read again for the automaton).  Per cell and method, over the queries every method of that run
solved (as summary.md's medians): the median search time, median collision checks and median
expansions (Random-MMP: tree iterations); and G_MAM's state and edge counts, beside those of
the automaton with complete SIGs for the same n and k (what the SIGs prune).  Prints a
Markdown table and draws the figure.
"""
from __future__ import annotations

import argparse
import json
import statistics
import sys
from pathlib import Path

from gmam_planner.automaton import build_automaton, generic_arms
from gmam_planner.cell.parse import load_cell

ROOT = Path(__file__).resolve().parent.parent
LABELS = {"gmam": "G_MAM", "random_mmp": "Random-MMP", "random_mmp_roadmap": "Random-MMP (roadmaps)",
          "random_mmp_online": "Random-MMP (online)"}


def _median(values: list[float]) -> float | None:
    return float(statistics.median(values)) if values else None


def run_stats(run: Path) -> dict:
    """The figures of one bench folder."""
    doc = json.loads((run / "results.json").read_text())
    meta, rows = doc["meta"], doc["rows"]
    cell_file = Path(meta["params_file"])
    cell = load_cell(cell_file if cell_file.is_absolute() else ROOT / cell_file)
    methods = list(meta["methods"])
    by = {(r["query"], r["method"]): r for r in rows}
    queries = sorted({r["query"] for r in rows})
    common = [q for q in queries if all(by.get((q, m), {}).get("success") for m in methods)]
    out = {"cell": meta["cell"], "n": len(cell.arms), "k": cell.k, "seed": meta["seed"],
           "queries": len(queries), "solved_by_all": len(common), "cpu": meta["machine"]["cpu_model"],
           "methods": {}}
    for m in methods:
        solved = [by[(q, m)] for q in common]
        mine = [r for r in rows if r["method"] == m]
        out["methods"][m] = {
            "median_search_time": _median([r["search_time"] for r in solved]),
            "median_collision_checks": _median([r["collision_checks"] for r in solved]),
            "median_expansions": _median([r["expansions"] for r in solved]),
            "mean_path_duration": statistics.fmean([r["path_duration"] for r in solved]) if solved else None,
            "solved": sum(bool(r["success"]) for r in mine),
            "timeouts": sum(bool(r["timed_out"]) for r in mine), "rows": len(mine)}
    s = build_automaton(cell.arms, cell.k, cell.sig_s, cell.sig_h).summary()
    full = build_automaton(generic_arms(len(cell.arms)), cell.k, None, None).summary()
    out["automaton"] = {"states": s["stable_states"] + s["handoff_states"], "edges": s["total_edges"],
                        "complete_states": full["stable_states"] + full["handoff_states"],
                        "complete_edges": full["total_edges"]}
    return out


def markdown(stats: list[dict]) -> str:
    methods = list(dict.fromkeys(m for s in stats for m in s["methods"]))
    head = ["n", "cell", "solved by all"]
    for m in methods:
        lab = LABELS.get(m, m)
        head += [f"{lab} median search", f"{lab} median checks", f"{lab} median expansions"]
    head += ["G_MAM states / edges", "complete SIGs: states / edges"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for s in stats:
        cells = [str(s["n"]), s["cell"], f"{s['solved_by_all']} / {s['queries']}"]
        for m in methods:
            f = s["methods"].get(m)
            if f is None or f["median_search_time"] is None:
                cells += ["", "", ""]
                continue
            cells += [f"{f['median_search_time']:.2f} s", f"{f['median_collision_checks']:,.0f}",
                      f"{f['median_expansions']:.0f}"]
        a = s["automaton"]
        cells += [f"{a['states']} / {a['edges']}", f"{a['complete_states']} / {a['complete_edges']}"]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def plot(stats: list[dict], path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from gmam_planner.util.files import replace_atomically

    stats = sorted(stats, key=lambda s: s["n"])
    ns = [s["n"] for s in stats]
    methods = list(dict.fromkeys(m for s in stats for m in s["methods"]))
    fig, axes = plt.subplots(1, 4, figsize=(17, 4.2))
    panels = [("median_search_time", "median search time (s)"),
              ("median_collision_checks", "median collision checks"),
              ("median_expansions", "median expansions / tree iterations")]
    for ax, (key, title) in zip(axes, panels):
        for m in methods:
            pts = [(s["n"], s["methods"][m][key]) for s in stats
                   if m in s["methods"] and s["methods"][m][key] is not None]
            if pts:
                ax.plot(*zip(*pts), marker="o", label=LABELS.get(m, m))
        ax.set_yscale("log")
        ax.set_xticks(ns)
        ax.set_xlabel("arms n")
        ax.set_title(title)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    ax = axes[3]
    for key, label, style in (("states", "G_MAM states (cell's SIGs)", "o-"),
                              ("edges", "G_MAM edges (cell's SIGs)", "s-"),
                              ("complete_states", "states, complete SIGs", "o--"),
                              ("complete_edges", "edges, complete SIGs", "s--")):
        ax.plot(ns, [s["automaton"][key] for s in stats], style, label=label)
    ax.set_yscale("log")
    ax.set_xticks(ns)
    ax.set_xlabel("arms n")
    ax.set_title("automaton size (k = 1)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    cells = ", ".join(f"n={s['n']} {s['cell']} (seed {s['seed']}, {s['solved_by_all']}/{s['queries']})"
                      for s in stats)
    fig.suptitle(f"Cost against the number of arms; medians over the queries every method solved: {cells}",
                 fontsize=9)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    replace_atomically(path, lambda tmp: fig.savefig(tmp, dpi=110, format="png"))
    plt.close(fig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("runs", nargs="+", type=Path, metavar="RUN_DIR")
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "bench" / "scaling.png")
    ap.add_argument("--json", action="store_true", help="print the figures as JSON too")
    args = ap.parse_args(argv)
    stats = sorted((run_stats(r) for r in args.runs), key=lambda s: s["n"])
    print(markdown(stats))
    if args.json:
        print(json.dumps(stats))
    plot(stats, args.out)
    print(f"figure: {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
