"""The pybullet scene of a cell (gmam_planner.world.scene): the merged Baxter model against the
URDF as written, and a quiet start-up."""
from __future__ import annotations

import numpy as np
import pybullet
import pytest

from conftest import CONFIG
from gmam_planner.cell.model import ARM_JOINTS
from gmam_planner.world.baxter_model import BAXTER_SRDF, BAXTER_URDF, FINGER_OPEN, srdf_disabled_pairs


def test_merged_model_agrees_with_unmerged_urdf(shelves):
    """Merging fixed links never misses a self/robot collision of the original model."""
    pb = pybullet.connect(pybullet.DIRECT)
    try:
        share = shelves.scene.share
        r = pybullet.loadURDF(str(share / BAXTER_URDF), [0, 0, 0.93], useFixedBase=True,
                              flags=pybullet.URDF_USE_SELF_COLLISION, physicsClientId=pb)
        info = [pybullet.getJointInfo(r, j, physicsClientId=pb)
                for j in range(pybullet.getNumJoints(r, physicsClientId=pb))]
        link = {i[12].decode(): i[0] for i in info}
        link["base"] = -1
        for pair in srdf_disabled_pairs(share / BAXTER_SRDF):
            a, b = tuple(pair)
            if a in link and b in link:
                pybullet.setCollisionFilterPair(r, r, link[a], link[b], 0, physicsClientId=pb)
        joint = {i[1].decode(): i[0] for i in info}
        for name, j in joint.items():
            if name.endswith("_l_finger_joint"):
                pybullet.resetJointState(r, j, FINGER_OPEN, physicsClientId=pb)
            elif name.endswith("_r_finger_joint"):
                pybullet.resetJointState(r, j, -FINGER_OPEN, physicsClientId=pb)
        name = {v: k for k, v in link.items()}
        rng = np.random.default_rng(5)
        missed = extra = n = 0
        for arm in ("left", "right"):
            other = ("right_", "r_gripper") if arm == "left" else ("left_", "l_gripper")
            js = [joint[f"{arm}_{j}"] for j in ARM_JOINTS]
            for _ in range(300):
                q = shelves.sample_config(arm, rng)
                ours = shelves.arm_valid(arm, q) or all(
                    "obstacle/" in a + b for a, b, _ in shelves.colliding_pairs())
                pybullet.resetJointStatesMultiDof(r, js, [[v] for v in q], physicsClientId=pb)
                pybullet.performCollisionDetection(physicsClientId=pb)
                theirs = not any(c[8] < -1e-4 and not name[c[3]].startswith(other)
                                 and not name[c[4]].startswith(other)
                                 for c in pybullet.getContactPoints(physicsClientId=pb))
                missed += ours and not theirs
                extra += theirs and not ours
                n += 1
            shelves.set_config(arm, shelves.home(arm))
        assert missed == 0
        # the root's members are checked with their own SRDF pairs, exactly as unmerged; a
        # merged moving link may still be checked where only some of its members should be
        assert extra <= 0.01 * n, (extra, n)
    finally:
        pybullet.disconnect(pb)


@pytest.mark.slow
def test_pybullet_prints_nothing_on_import_connect_and_load():
    """pybullet's C-level chatter (build time, ``argv[0]=``, merged links) stays off the
    terminal of every CLI command and node that builds a workcell."""
    import subprocess
    import sys

    code = ("from gmam_planner.cell import load_cell; from gmam_planner.world import Workcell; "
            f"Workcell(load_cell({str(CONFIG / 'shelves.yaml')!r}, "
            "require_geometry=True)).close()")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert "build time" not in r.stdout + r.stderr and "argv[0]" not in r.stdout + r.stderr
    assert r.stdout == ""
