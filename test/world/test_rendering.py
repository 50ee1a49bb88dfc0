"""Pictures of a workcell (gmam_planner.world.rendering), on the real cell files
(config/shelves.yaml, config/table.yaml; conftest's `shelves` and `table`)."""
from __future__ import annotations

import numpy as np

from gmam_planner.cell.geometry import Pose


def test_a_render_is_a_png_of_the_asked_size(shelves, tmp_path):
    path = shelves.renderer.render(tmp_path / "cell.png", width=160, height=120)
    from PIL import Image
    img = Image.open(path)
    assert img.size == (160, 120)
    rgb = shelves.renderer.render_frame(width=64, height=48)
    assert rgb.shape == (48, 64, 3) and rgb.dtype == np.uint8 and rgb.std() > 5
    frames = shelves.renderer.render_frames([(None, None),
                                             ({"left": shelves.home("left")}, Pose.of((0.6, 0.0, 1.1)))],
                                            width=32, height=24)
    assert len(frames) == 2 and frames[1].shape == (24, 32, 3)
    assert shelves.object_pose is not None
    shelves.set_object_pose(None)
