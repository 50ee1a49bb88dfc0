"""Cache corruption for ``gmam soak``: the cell's artifact cache entry copied, corrupted one file
at a time, loaded through :class:`~gmam_planner.preprocessing.cache.ArtifactCache` and, for a
few, rebuilt by a preprocessing run (ROS-free; see :mod:`gmam_planner.ros.soak`)."""

from __future__ import annotations

import json
import logging
import random
import time
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .soak_plan import progress_bar

if TYPE_CHECKING:
    from ..cell.model import Cell
    from .soak_plan import SoakConfig


class _Reasons(logging.Handler):
    def __init__(self):
        super().__init__(logging.WARNING)
        self.seen: list[str] = []

    def emit(self, record: logging.LogRecord) -> None:
        self.seen.append(record.getMessage())


def _same(a, b) -> bool:
    from ..preprocessing.cache import artifacts_to_arrays

    x, y = artifacts_to_arrays(a), artifacts_to_arrays(b)
    return x.keys() == y.keys() and all(np.array_equal(x[k], y[k]) for k in x)


def run_corruptions(config: SoakConfig, cell: Cell, tmp: Path) -> dict:
    """Corrupt the cell's cache entry one file at a time; count detected, rebuilt, accepted."""
    from ..preprocessing.cache import ArtifactCache, cache_key, cache_root
    from ..preprocessing.pipeline import preprocess

    key = cache_key(cell)
    source = ArtifactCache(cache_root(cell))
    manifest = json.loads(source.manifest_path(key).read_text())
    files = {"manifest": source.manifest_path(key).name, "payload": manifest["payload"]}
    root = tmp / "cache"
    root.mkdir()
    originals = {name: (source.root / name).read_bytes() for name in files.values()}

    def restore() -> None:
        for p in root.iterdir():
            p.unlink()
        for name, data in originals.items():
            (root / name).write_bytes(data)

    restore()
    cache = ArtifactCache(root)
    original = cache.load(key)
    if original is None:
        raise RuntimeError(f"the cache entry {key[:12]} does not load before any corruption")
    rng = random.Random(config.seed + 2)
    handler = _Reasons()
    logger = logging.getLogger("gmam_planner.preprocessing.cache")
    logger.addHandler(handler)
    propagate, logger.propagate = logger.propagate, False
    trials: list[dict] = []
    try:
        with progress_bar(config.corruptions, config.progress, "corruptions") as bar:
            for i in range(config.corruptions):
                which = rng.choice(sorted(files))
                name = files[which]
                data = bytearray(originals[name])
                offsets = sorted(rng.sample(range(len(data)), rng.randint(1, 3)))
                for at in offsets:
                    data[at] = (data[at] + rng.randint(1, 255)) % 256
                (root / name).write_bytes(bytes(data))
                handler.seen.clear()
                got = cache.load(key)
                trial = {
                    "file": which,
                    "bytes": len(data),
                    "offsets": offsets,
                    "detected": got is None,
                    "reason": handler.seen[-1] if handler.seen else "",
                    "identical_content": got is not None and _same(got, original),
                }
                if got is None and i < config.rebuilds:
                    t0 = time.monotonic()
                    rebuilt, report = preprocess(cell, cache_dir=root, progress=False)
                    again = cache.load(key)
                    trial.update(
                        rebuild_s=time.monotonic() - t0,
                        recomputed=not report.loaded_from_cache,
                        rebuilt=(
                            not report.loaded_from_cache
                            and again is not None
                            and _same(again, original)
                            and _same(rebuilt, original)
                        ),
                    )
                trials.append(trial)
                restore()
                bar.update(1)
    finally:
        logger.removeHandler(handler)
        logger.propagate = propagate
    return {
        "corruptions": len(trials),
        "manifests": sum(1 for t in trials if t["file"] == "manifest"),
        "payloads": sum(1 for t in trials if t["file"] == "payload"),
        "detected": sum(1 for t in trials if t["detected"]),
        "wrongly_accepted": sum(1 for t in trials if not t["detected"]),
        "rebuild_tried": sum(1 for t in trials if "rebuilt" in t),
        "rebuilt": sum(1 for t in trials if t.get("rebuilt")),
        "rebuild_s": [round(t["rebuild_s"], 1) for t in trials if "rebuild_s" in t],
        "files": {k: len(originals[v]) for k, v in files.items()},
        "trials": trials,
    }
