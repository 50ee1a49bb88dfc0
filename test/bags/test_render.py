"""A recorded plan drawn to a GIF or PNG frames (gmam_planner.bags.render), with a fake
workcell that records what it is asked to draw, and with the real one."""

import numpy as np
import pytest

from bag_fixtures import ARM_JOINTS
from conftest import CONFIG


class FakeWorkcell:
    """Records what render_bag asks for (the real Workcell takes seconds to load)."""

    def __init__(self):
        from gmam_planner.cell.parse import cell_from_params
        self.cell = cell_from_params({"arms": ["a_left", "b_left", "c"], "k": 1})
        self.calls = []
        self.renderer = self  # a Workcell draws through its renderer

    def joint_names(self, arm):
        robot, side = {"a_left": ("baxter_a", "left"), "b_left": ("baxter_b", "left"), "c": ("nobody",
                                                                                             "left")}[arm]
        return [f"{robot}/{side}_{j}" for j in ARM_JOINTS]

    def set_object_pose(self, pose):
        pass

    def render_frame(self, configs, object_pose, width, height, camera=None):
        self.calls.append(({k: np.array(v) for k, v in configs.items()}, object_pose))
        return np.full((height, width, 3), 10 * len(self.calls), dtype=np.uint8)


def test_render_bag_frame_selection(written):
    PIL = pytest.importorskip("PIL.Image")
    from gmam_planner.bags import render_bag
    directory, path, plan = written
    fake = FakeWorkcell()
    gif = render_bag(path, directory / "x.gif", fake, fps=4, width=8, height=6)
    with PIL.open(gif) as img:
        assert img.n_frames == 7 and img.info["duration"] == 250  # 0 .. 1.25 and 1.3
    assert len(fake.calls) == 7 and set(fake.calls[0][0]) == {"a_left", "b_left"}  # "c" is not in the bag
    first, last = fake.calls[0], fake.calls[-1]
    np.testing.assert_allclose(first[0]["a_left"], plan.trajectory.positions[0, :7])
    np.testing.assert_allclose(last[0]["b_left"], plan.trajectory.positions[-1, 14:])
    np.testing.assert_allclose(last[1].position, plan.trajectory.object_poses[-1, :3])


def test_rendering_frames_again_leaves_no_frame_of_the_earlier_render(written):
    pytest.importorskip("PIL.Image")
    from gmam_planner.bags import render_bag
    directory, path, _ = written
    frames = directory / "frames_again"
    render_bag(path, frames, FakeWorkcell(), fps=4, width=8, height=6)
    (frames / "notes.txt").write_text("mine")
    assert len(list(frames.glob("frame_*.png"))) == 7
    render_bag(path, frames, FakeWorkcell(), fps=1, width=8, height=6)
    assert sorted(p.name for p in frames.iterdir()) == ["frame_0000.png", "frame_0001.png", "frame_0002.png",
                                                        "notes.txt"]  # 0, 1 and the end 1.3 s


@pytest.mark.slow
def test_render_bag_gif_and_frames(written):
    """The real pybullet workcell (slow: loads two Baxters)."""
    pytest.importorskip("pybullet")
    PIL = pytest.importorskip("PIL.Image")
    cell_file = CONFIG / "table.yaml"
    if not cell_file.is_file():
        pytest.skip("config/table.yaml not present")
    from gmam_planner.bags import render_bag
    from gmam_planner.cell.parse import load_cell
    from gmam_planner.world import Workcell, WorkcellError
    try:
        wc = Workcell(load_cell(cell_file, require_geometry=True))
    except (WorkcellError, FileNotFoundError) as exc:
        pytest.skip(f"no Baxter workcell here: {exc}")
    directory, path, plan = written
    try:
        gif = render_bag(path, directory / "anim.gif", wc, fps=2, width=64, height=48)
        with PIL.open(gif) as img:
            assert img.size == (64, 48) and img.n_frames == 4  # 0, 0.5, 1.0 and the end 1.3
        # the workcell ends at the bag's last joint state
        np.testing.assert_allclose(wc.config("b_left"), plan.trajectory.positions[-1, 14:], atol=1e-9)
        frames = render_bag(path, directory / "frames", wc, fps=5, width=32, height=24, max_frames=1)
        assert sorted(p.name for p in frames.iterdir()) == ["frame_0000.png"]
    finally:
        wc.close()
