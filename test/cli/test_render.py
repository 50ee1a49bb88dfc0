"""`gmam render` (gmam_planner.cli.render): a cell that cannot be drawn is named by its parameter."""

from __future__ import annotations

from cell_fixtures import shelves_edited
from conftest import CONFIG
from gmam_planner.cli.main import main

SHELVES = str(CONFIG / "shelves.yaml")
POSES = ["--start", "0.55,1.10,0.822", "--goal", "0.47,-0.96,0.772"]


def test_an_obstacle_where_the_arms_rest_is_named_with_what_it_touches(tmp_path, capsys):
    def block(p):
        p["obstacles"].append("blob")
        p["obstacle"]["blob"] = {"size": [1.0, 1.0, 1.0], "position": [0.0, 0.0, 1.0]}
    assert main(["render", "--params", shelves_edited(tmp_path, block), "--out",
                 str(tmp_path / "c.png")]) == 2
    err = capsys.readouterr().err
    assert "parameter 'obstacle.blob.position' = [0.0, 0.0, 1.0]: no collision-free rest configuration" in err
    assert "touches obstacle/blob" in err and "Traceback" not in err


def test_a_params_file_that_cannot_be_read_is_named_as_the_option(tmp_path, capsys):
    assert main(["render", "--params", str(tmp_path / "none.yaml"), "--out", str(tmp_path / "c.png")]) == 2
    assert f"parameter '--params' = '{tmp_path / 'none.yaml'}': cannot read file" in capsys.readouterr().err


def test_a_shipped_cell_is_drawn_to_a_png_of_the_size_asked(tmp_path, capsys):
    from PIL import Image
    out = tmp_path / "six_arms.png"
    assert main(["render", "--params", str(CONFIG / "six_arms.yaml"), "--out", str(out), "--width", "80",
                 "--height", "60"]) == 0
    assert f"wrote {out}" in capsys.readouterr().out
    with Image.open(out) as im:
        assert im.size == (80, 60) and len(set(im.convert("RGB").getdata())) > 1  # not a blank frame
