"""On-disk cache of preprocessing artifacts: hash key, atomic writes, corruption detection.

An entry for key ``K`` in the cache root is two files:

* ``K.<sha16>.npz``: the payload, every array of an :class:`~gmam_planner.artifacts.Artifacts`
  plus one JSON document (stored as a numpy unicode scalar) describing the structure.  It is
  read with ``allow_pickle=False``; nothing is ever pickled.
* ``K.json``: the manifest, naming the payload file and holding its sha256, the cache
  format, the key and the versions that went into the key, and a sha256 of itself
  (``manifest_sha256``, of the manifest without that field), so that a byte changed in a field
  that nothing else checks (``created``, ``cell_hash``, a key's name, the layout) is found too:
  the file must be byte for byte what :func:`write_entry` writes for what it holds.

The manifest is the commit point.  A save writes the payload under a new, content-named
file (temp file + fsync + ``os.replace``), then the manifest the same way, then removes the
payloads of that key the manifest no longer names.  A crash at any point leaves either the
previous entry or the new one, never a mix: a payload without a manifest is invisible.
Writers hold an exclusive lock on the cache directory and readers a shared one, so one
writer's clean-up cannot delete the payload another writer's manifest has just named.
:meth:`ArtifactCache.load` returns None, with a warning that says why, for a manifest or
payload that is unreadable, truncated, of another format, key or versions, or whose
checksum does not match; the caller then rebuilds and saves over it.
"""
from __future__ import annotations

import contextlib
import fcntl
import hashlib
import io
import json
import logging
import os
import time
from importlib import metadata
from pathlib import Path
from typing import Any, Callable, Iterator, Mapping, Sequence

import numpy as np

from ..cell.geometry import Pose
from ..cell.model import Cell, expand_path
from ..util.files import write_bytes_atomically
from .artifacts import ArmGrasp, Artifacts, Grasp, Handoff, Heuristic, Roadmap, StablePose

log = logging.getLogger(__name__)

MANIFEST_SHA = "manifest_sha256"  # the manifest's own checksum, of the manifest without it

CACHE_FORMAT = 1


def _dist_version(name: str) -> str:
    try:
        return metadata.version(name)
    except metadata.PackageNotFoundError:
        return "unknown"


def versions() -> dict[str, str]:
    """The versions that change what preprocessing produces (part of the cache key): the
    libraries' and that of preprocessing's own code (:mod:`~gmam_planner.code_digest`, so a
    checkout whose preprocessing differs does not read artifacts the other one computed)."""
    from .. import __version__
    from ..util.code_digest import code_digest
    return {
        "gmam_planner": __version__,
        "preprocessing_code": code_digest("preprocessing.pipeline")[:16],
        "pybullet": _dist_version("pybullet"),
        "ompl": _dist_version("ompl"),
        "example-robot-data": _dist_version("example-robot-data"),  # the Baxter model
        "numpy": np.__version__,
        "cache_format": str(CACHE_FORMAT),
    }


def cache_key(cell: Cell) -> str:
    """sha256 of the cell digest and :func:`versions` (package, code, pybullet, ompl, the
    robot model's package, numpy, CACHE_FORMAT)."""
    doc = json.dumps({"cell": cell.digest(), "versions": versions()}, sort_keys=True)
    return hashlib.sha256(doc.encode()).hexdigest()


# ---- (de)serialisation ---------------------------------------------------------------------

def _pose_rows(poses: list[Pose]) -> np.ndarray:
    return np.array([p.as_list() for p in poses], dtype=float).reshape(-1, 7)


def _row_pose(row: np.ndarray) -> Pose:
    return Pose(np.array(row[:3], dtype=float), np.array(row[3:], dtype=float))


def artifacts_to_arrays(a: Artifacts) -> dict[str, np.ndarray]:
    """Flatten an :class:`Artifacts` into named arrays (no object arrays)."""
    arrays: dict[str, np.ndarray] = {}
    arm_index: dict[str, int] = {}
    ag_grasp: list[list[int]] = []
    ag_q: list[list[np.ndarray]] = []

    def arm_id(arm: str) -> int:
        if arm not in arm_index:
            arm_index[arm] = len(arm_index)
            ag_grasp.append([])
            ag_q.append([])
        return arm_index[arm]

    def push(ag: ArmGrasp) -> list:
        i = arm_id(ag.arm)
        ag_grasp[i].append(int(ag.grasp))
        ag_q[i].append(np.asarray(ag.q, dtype=float))
        return [i, len(ag_grasp[i]) - 1]

    meta: dict[str, Any] = {"cell_hash": a.cell_hash}
    meta["grasps"] = [int(g.index) for g in a.grasps]
    arrays["grasp_poses"] = _pose_rows([g.gripper_in_object for g in a.grasps])

    meta["stable_poses"] = []
    for sp in a.stable_poses:
        meta["stable_poses"].append({
            "index": int(sp.index), "surface": sp.surface,
            "grasps": [[arm, [push(ag) for ag in ags]] for arm, ags in sp.grasps.items()],
        })
    arrays["stable_poses"] = _pose_rows([sp.pose for sp in a.stable_poses])

    meta["handoffs"] = []
    for h in a.handoffs:
        meta["handoffs"].append({
            "index": int(h.index), "sets": [list(s) for s in h.sets],
            "first": [push(ag) for ag in h.first], "second": [push(ag) for ag in h.second],
        })
    arrays["handoff_poses"] = _pose_rows([h.pose for h in a.handoffs])

    meta["home"] = list(a.home)
    for i, arm in enumerate(a.home):
        arrays[f"home_{i}"] = np.asarray(a.home[arm], dtype=float)

    meta["roadmaps"] = []
    for i, (arm, rm) in enumerate(a.roadmaps.items()):
        meta["roadmaps"].append({"key": arm, "arm": rm.arm, "joint_names": list(rm.joint_names)})
        arrays[f"roadmap_{i}_vertices"] = np.asarray(rm.vertices, dtype=float)
        arrays[f"roadmap_{i}_edges"] = np.asarray(rm.edges, dtype=np.int64).reshape(-1, 2)
        arrays[f"roadmap_{i}_costs"] = np.asarray(rm.costs, dtype=float)

    if a.heuristic is None:
        meta["heuristic"] = None
    else:
        meta["heuristic"] = {"state_names": list(a.heuristic.state_names)}
        arrays["heuristic_costs"] = np.asarray(a.heuristic.costs, dtype=float)

    meta["arms"] = list(arm_index)
    for arm, i in arm_index.items():
        arrays[f"ag_{i}_grasp"] = np.array(ag_grasp[i], dtype=np.int64)
        qs = ag_q[i]
        dof = len(qs[0]) if qs else 0
        if any(len(q) != dof for q in qs):
            raise ValueError(f"arm {arm}: grasp configurations of different lengths")
        arrays[f"ag_{i}_q"] = np.array(qs, dtype=float).reshape(len(qs), dof)
    arrays["meta"] = np.array(json.dumps(meta))
    return arrays


def artifacts_from_arrays(z: Mapping[str, np.ndarray]) -> Artifacts:
    meta = json.loads(str(z["meta"][()]))
    arms = meta["arms"]
    grasp_idx = [z[f"ag_{i}_grasp"] for i in range(len(arms))]
    grasp_q = [z[f"ag_{i}_q"] for i in range(len(arms))]

    def pull(ref: Sequence[int]) -> ArmGrasp:
        i, j = ref
        return ArmGrasp(arms[i], int(grasp_idx[i][j]), np.array(grasp_q[i][j], dtype=float))

    gp = z["grasp_poses"]
    grasps = [Grasp(idx, _row_pose(gp[n])) for n, idx in enumerate(meta["grasps"])]
    spp = z["stable_poses"]
    stable = [StablePose(d["index"], d["surface"], _row_pose(spp[n]),
                         {arm: [pull(r) for r in refs] for arm, refs in d["grasps"]})
              for n, d in enumerate(meta["stable_poses"])]
    hp = z["handoff_poses"]
    handoffs = [Handoff(d["index"], (tuple(d["sets"][0]), tuple(d["sets"][1])), _row_pose(hp[n]),
                        tuple(pull(r) for r in d["first"]), tuple(pull(r) for r in d["second"]))
                for n, d in enumerate(meta["handoffs"])]
    home = {arm: np.array(z[f"home_{i}"], dtype=float) for i, arm in enumerate(meta["home"])}
    roadmaps = {d["key"]: Roadmap(d["arm"], list(d["joint_names"]), np.array(z[f"roadmap_{i}_vertices"]),
                                  np.array(z[f"roadmap_{i}_edges"]), np.array(z[f"roadmap_{i}_costs"]))
                for i, d in enumerate(meta["roadmaps"])}
    heuristic = None
    if meta["heuristic"] is not None:
        heuristic = Heuristic(list(meta["heuristic"]["state_names"]), np.array(z["heuristic_costs"]))
    return Artifacts(meta["cell_hash"], grasps, stable, handoffs, home, roadmaps, heuristic)


# ---- files ---------------------------------------------------------------------------------

def cache_root(cell: Cell, cache_dir: str | Path | None = None) -> Path:
    """The cache directory of ``cell`` (its artifacts and warm cache): ``cache_dir``, else the
    cell's ``preprocessing.cache_dir``, ``~`` expanded."""
    return expand_path(str(cache_dir) if cache_dir is not None else cell.preprocessing.cache_dir)


STALE_TEMP_S = 3600.0  # a temp file this old belongs to a writer that died


def remove_stale_temps(root: Path, stem: str) -> None:
    """The temp files of an entry's writers that died (killed between write and rename),
    older than STALE_TEMP_S; run whenever the entry is read or written, so they do not pile up
    beside an entry that is only ever loaded."""
    now = time.time()
    for p in Path(root).glob(f".{stem}.*.tmp"):
        try:
            if now - p.stat().st_mtime > STALE_TEMP_S:
                p.unlink(missing_ok=True)
        except OSError:
            pass


@contextlib.contextmanager
def directory_lock(root: Path, exclusive: bool) -> Iterator[None]:
    """``flock`` on the directory itself (no lock file to leave behind; the kernel drops it
    when a holder dies).  Where the file system cannot lock (some network mounts), entries
    are read and written unlocked, as before."""
    try:
        fd = os.open(root, os.O_RDONLY | os.O_DIRECTORY)
    except OSError:
        yield
        return
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX if exclusive else fcntl.LOCK_SH)
        except OSError:
            pass
        yield
    finally:
        os.close(fd)  # releases the lock


def write_entry(root: Path, stem: str, arrays: dict[str, np.ndarray], fields: dict[str, Any]) -> tuple[Path,
                                                                                                       str]:
    """Write one cache entry: the payload ``<stem>.<sha16>.npz`` (``arrays``), then the manifest
    ``<stem>.json`` (``fields`` plus the payload's name, size and sha256), each atomically; the
    manifest is the commit point.  Returns the manifest path and the payload name."""
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    payload = buf.getvalue()
    sha = hashlib.sha256(payload).hexdigest()
    name = f"{stem}.{sha[:16]}.npz"
    manifest = {"created": time.time(), **fields,
                "payload": name, "payload_sha256": sha, "payload_bytes": len(payload)}
    manifest[MANIFEST_SHA] = hashlib.sha256(manifest_text(manifest)).hexdigest()
    text = manifest_text(manifest)
    mpath = root / f"{stem}.json"
    with directory_lock(root, exclusive=True):
        # ".tmp" temp files: what remove_stale_temps clears after a writer that died
        write_bytes_atomically(root / name, payload, suffix=".tmp")
        write_bytes_atomically(mpath, text, suffix=".tmp")
        for p in root.glob(f"{stem}.*.npz"):  # payloads the manifest no longer names
            if p.name != name:
                p.unlink(missing_ok=True)
        remove_stale_temps(root, stem)
    return mpath, name


def manifest_text(manifest: dict) -> bytes:
    """The bytes of a manifest file: sorted keys, one-space indent, ASCII."""
    return json.dumps(manifest, indent=1, sort_keys=True).encode()


def manifest_problem(raw: bytes, manifest: dict) -> str | None:
    """Why a manifest file's bytes ``raw`` (parsed: ``manifest``) are not what was written:
    its own checksum missing or not matching, or the bytes not the ones its content is written
    as (a change JSON parsing forgives: white space, an escape); None when they are."""
    want = manifest.get(MANIFEST_SHA)
    if not isinstance(want, str):
        return "manifest has no checksum (written before there was one, or edited)"
    rest = {k: v for k, v in manifest.items() if k != MANIFEST_SHA}
    if hashlib.sha256(manifest_text(rest)).hexdigest() != want or raw != manifest_text(manifest):
        return "manifest checksum mismatch"
    return None


def read_entry(mpath: Path, stem: str, expected: list[tuple[str, Any, Callable[[Any], str]]],
               decode: Callable[[Any], Any]) -> tuple[dict, Any] | str:
    """The manifest and ``decode(npz)`` of the payload of the entry whose manifest is ``mpath``
    (see write_entry), or why it is unusable: unreadable, not an object, a manifest field that
    differs from ``expected`` (field, wanted value, the reason given the value found), a bad
    payload name, an unreadable, truncated or corrupted payload, one that does not decode."""
    with directory_lock(mpath.parent, exclusive=False):
        remove_stale_temps(mpath.parent, stem)
        got = _read_entry_bytes(mpath, stem, expected)
    if isinstance(got, str):
        return got
    manifest, payload = got
    try:
        with np.load(io.BytesIO(payload), allow_pickle=False) as z:
            return manifest, decode(z)
    except Exception as exc:  # noqa: BLE001 - malformed structure despite a matching checksum
        return f"payload does not decode: {type(exc).__name__}: {exc}"


def _read_entry_bytes(mpath: Path, stem: str, expected) -> tuple[dict, bytes] | str:
    try:
        raw = mpath.read_bytes()
        manifest = json.loads(raw.decode())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        return f"manifest unreadable: {exc}"
    if not isinstance(manifest, dict):
        return "manifest is not a JSON object"
    for name, want, why in expected:
        if manifest.get(name) != want:
            return why(manifest.get(name))
    name = manifest.get("payload")
    if not isinstance(name, str) or "/" in name or not name.startswith(f"{stem}."):
        return f"bad payload name {name!r}"
    problem = manifest_problem(raw, manifest)  # after the fields' own checks, which say more
    if problem:
        return problem
    try:
        payload = (mpath.parent / name).read_bytes()
    except OSError as exc:
        return f"payload unreadable: {exc}"
    if len(payload) != manifest.get("payload_bytes"):
        return f"payload truncated: {len(payload)} bytes, manifest says {manifest.get('payload_bytes')}"
    if hashlib.sha256(payload).hexdigest() != manifest.get("payload_sha256"):
        return "payload checksum mismatch"
    return manifest, payload


class ArtifactCache:
    """Artifacts on disk under ``root``, one entry per :func:`cache_key`."""

    def __init__(self, root: str | Path):
        self.root = Path(root).expanduser()

    def manifest_path(self, key: str) -> Path:
        return self.root / f"{key}.json"

    def save(self, key: str, artifacts: Artifacts) -> Path:
        """Store ``artifacts`` under ``key`` atomically; returns the manifest path."""
        self.root.mkdir(parents=True, exist_ok=True)
        mpath, name = write_entry(self.root, key, artifacts_to_arrays(artifacts),
                                  {"format": CACHE_FORMAT, "key": key, "versions": versions(),
                                   "cell_hash": artifacts.cell_hash})
        return mpath

    def load(self, key: str) -> Artifacts | None:
        """The entry for ``key``, or None (miss, or a warning saying why it is unusable)."""
        mpath = self.manifest_path(key)
        if not mpath.exists():
            log.info("artifact cache: no entry %s in %s", key[:12], self.root)
            return None

        def bad(why: str) -> None:
            log.warning("artifact cache entry %s unusable (%s); it will be rebuilt", mpath, why)
            return None

        got = read_entry(mpath, key, [
            ("format", CACHE_FORMAT, lambda v: f"cache format {v!r}, this build reads {CACHE_FORMAT}"),
            ("key", key, lambda v: "manifest belongs to another key"),
            ("versions", versions(), lambda v: f"stale: written by {v}, running {versions()}"),
        ], artifacts_from_arrays)
        return bad(got) if isinstance(got, str) else got[1]


__all__ = ["ArtifactCache", "CACHE_FORMAT", "MANIFEST_SHA", "artifacts_from_arrays", "artifacts_to_arrays",
           "cache_key", "cache_root", "directory_lock", "manifest_problem", "manifest_text", "read_entry",
           "remove_stale_temps", "versions", "write_entry"]
