"""`gmam automaton`: JSON counts, readable summary, plots, and errors on bad input."""
from __future__ import annotations

import json
import subprocess
import sys
from math import comb

import pytest

from conftest import CONFIG, write_params
from gmam_planner.cli.main import main


def run_json(capsys, *argv) -> dict:
    assert main(["automaton", *argv, "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def test_generic_n_k_json(capsys):
    out = run_json(capsys, "--arms", "6", "--k", "1")
    assert out["stable_states"] == 6 and out["handoff_states"] == 15
    assert out["total_edges"] - out["edges"]["handoff_regrasp"] == out["paper_edges"] == 117
    assert set(out) == {"arms", "k", "stable_states", "handoff_states", "edges", "total_edges", "paper_edges"}


def test_cell_json_and_full(capsys):
    out = run_json(capsys, "--params", str(CONFIG / "table.yaml"))
    assert out["k"] == 1 and len(out["arms"]) == 4 and out["handoff_states"] == 5
    full = run_json(capsys, "--params", str(CONFIG / "table.yaml"), "--full")
    assert full["stable_states"] == 15 and full["handoff_states"] == 105


def test_readable_summary(capsys):
    assert main(["automaton", "--arms", "3", "--k", "2"]) == 0
    text = capsys.readouterr().out
    assert "3 stable" in text and "handoff_handoff" in text


def test_plot_and_fig7(tmp_path, capsys):
    plot, fig7 = tmp_path / "a.png", tmp_path / "f7.png"
    assert main(["automaton", "--params", str(CONFIG / "table.yaml"), "--plot", str(plot)]) == 0
    assert main(["automaton", "--fig7", str(fig7)]) == 0
    for p in (plot, fig7):
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_plot_with_more_handoffs_than_fit_a_turn_apart_is_drawn(tmp_path):
    """105 handoffs on the inner circle (6 arms, k = 2): placing them used to loop forever."""
    plot = tmp_path / "g.png"
    subprocess.run([sys.executable, "-m", "gmam_planner.cli", "automaton", "--arms", "6", "--k", "2",
                    "--plot", str(plot)], check=True, capture_output=True, timeout=120)
    assert plot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize("count", [1, 5, 15, 17, 18, 105])
def test_no_two_handoffs_on_the_plot_overlap(count):
    """0.35 rad apart where that many fit, else evenly spaced (2 pi / count apart)."""
    import math

    import numpy as np

    from gmam_planner.bench.plots import _spread
    natural = list(np.random.default_rng(count).uniform(-math.pi, math.pi, count))
    natural[1:3] = natural[0:2] if count > 3 else natural[1:3]  # two pairs with the same direction
    placed = _spread(natural)
    gaps = [abs(math.remainder(a - b, 2 * math.pi)) for i, a in enumerate(placed) for b in placed[:i]]
    assert len(placed) == count and min(gaps, default=1.0) >= min(0.35, 2 * math.pi / count) - 1e-9


@pytest.mark.parametrize("argv,fragment", [
    (["--arms", "7", "--k", "3", "--plot", "big.png"], "22,680 edges, too many to draw legibly"),
    (["--arms", "3", "--k", "5"], "--k"),
    (["--arms", "0", "--k", "1"], "--arms"),
    (["--arms", "65", "--k", "1"], "--arms"),
    (["--arms", "30", "--k", "3", "--plot", "big.png"], "--plot"),
    ([], "--params"),
])
def test_bad_arguments_are_named(capsys, argv, fragment):
    assert main(["automaton", *argv]) == 2
    assert fragment in capsys.readouterr().err


def test_bad_cell_file_exit_code_and_message(tmp_path):
    path = write_params(tmp_path, 'arms: [a, b]\nk: 1\nsig_h: ["a:q"]')
    proc = subprocess.run([sys.executable, "-m", "gmam_planner.cli", "automaton", "--params", str(path)],
                          capture_output=True, text=True)
    assert proc.returncode == 2
    assert "sig_h" in proc.stderr and "unknown arm 'q'" in proc.stderr


def test_a_graph_too_large_to_build_is_counted_in_closed_form(capsys):
    """--arms 30 --k 3 has 33 billion edges: counted, not built, and said so."""
    from math import comb

    from gmam_planner.automaton import closed_form_counts
    out = run_json(capsys, "--arms", "30", "--k", "3")
    assert out["closed_form"] is True and len(out["arms"]) == 30
    assert {k: out[k] for k in ("stable_states", "handoff_states", "edges",
                                "total_edges")} == closed_form_counts(comb(30, 3))
    assert main(["automaton", "--arms", "30", "--k", "3"]) == 0
    assert "closed-form counts" in capsys.readouterr().out


def test_complete_sigs_too_large_to_build_are_refused_naming_the_sig(tmp_path, capsys):
    """20 arms in sets of 10 and no SIGs given: 184,756 arm sets, about 3e15 edges, which ran
    graph_node out of memory; the same arms with their SIGs listed build at once."""
    arms = "arms: [" + ", ".join(f"a{i}" for i in range(20)) + "]\nk: 10\n"
    assert main(["automaton", "--params", str(write_params(tmp_path, arms)), "--json"]) == 2
    err = capsys.readouterr().err
    assert "parameter 'sig_h' = None: not given, so complete: over the C(20, 10) = 184,756 arm sets" in err
    assert "list the edges the cell's geometry realises" in err and "Traceback" not in err
    sets = ["+".join(f"a{i}" for i in range(j, j + 10)) for j in (0, 10)]
    listed = write_params(tmp_path, arms + f'sig_s: ["{sets[0]}:{sets[1]}"]\nsig_h: [""]', name="listed.yaml")
    out = run_json(capsys, "--params", str(listed))
    assert out["stable_states"] == comb(20, 10) and out["edges"]["move"] == 1


def test_only_what_a_missing_sig_brings_counts_against_the_limit(tmp_path, capsys):
    """12 arms, k = 3, no handoffs, complete SIG_s: 220 arm sets and 24,530 edges build; the
    same arms with complete SIG_h (about 5 million edges) are refused naming sig_h; 30 arms in
    sets of 15 are refused naming k even with both SIGs listed (155 million stable states)."""
    arms = "arms: [" + ", ".join(f"a{i}" for i in range(12)) + "]\nk: 3\n"
    out = run_json(capsys, "--params", str(write_params(tmp_path, arms + 'sig_h: [""]', name="s.yaml")))
    assert out["total_edges"] == 2 * 220 + comb(220, 2) == 24_530
    complete_h = write_params(tmp_path, arms + 'sig_s: [""]', name="h.yaml")
    assert main(["automaton", "--params", str(complete_h)]) == 2
    assert "parameter 'sig_h' = None: not given, so complete" in capsys.readouterr().err
    many = "arms: [" + ", ".join(f"a{i}" for i in range(30)) + ']\nk: 15\nsig_s: [""]\nsig_h: [""]'
    assert main(["automaton", "--params", str(write_params(tmp_path, many, name="k.yaml"))]) == 2
    assert "parameter 'k' = 15: C(30, 15) = 155,117,520 arm sets" in capsys.readouterr().err


def test_the_exhaustive_graph_of_a_large_cell_is_counted_in_closed_form(tmp_path, capsys):
    from gmam_planner.automaton import closed_form_counts
    path = write_params(tmp_path, "arms: [" + ", ".join(f"a{i}" for i in range(20)) + ']\nk: 1\nsig_s: [""]')
    out = run_json(capsys, "--params", str(path), "--full")
    assert out["closed_form"] is True and out["arms"][:2] == ["a0", "a1"]
    assert out["total_edges"] == closed_form_counts(2 ** 20 - 1)["total_edges"]
    assert main(["automaton", "--params", str(path), "--full", "--k", "3"]) == 2  # as for a small cell
    assert "parameter '--k' = 3: --k goes with --arms" in capsys.readouterr().err


@pytest.mark.slow
def test_the_largest_graphs_still_built_agree_with_the_closed_form(capsys):
    """Just under the build limit the command builds the graph; its counts are the closed form's."""
    from math import comb

    from gmam_planner.automaton import BUILD_LIMIT, closed_form_counts
    built = run_json(capsys, "--arms", "12", "--k", "2")  # 148,137 edges
    assert "closed_form" not in built and built["total_edges"] <= BUILD_LIMIT
    assert built["edges"] == closed_form_counts(comb(12, 2))["edges"]
    full = run_json(capsys, "--arms", "6", "--full")  # 129,024 edges
    assert full["edges"] == closed_form_counts(2 ** 6 - 1)["edges"]
