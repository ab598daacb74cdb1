"""Shared helpers of the module's tests: roadmaps grown in a real scene, the CLI binary."""

import json
import os
import shutil
import subprocess

import numpy as np
import pytest

import roadmap_monitor as rm

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..", ".."))


def cli_binary():
    """The `roadmap-monitor` binary: $ROADMAP_MONITOR_BIN, else the release build."""
    path = os.environ.get("ROADMAP_MONITOR_BIN")
    if not path:
        target = os.environ.get("CARGO_TARGET_DIR", os.path.join(ROOT, "target"))
        path = os.path.join(target, "release", "roadmap-monitor")
    if not os.access(path, os.X_OK):
        pytest.fail(
            "roadmap-monitor binary not found at %s: build it (cargo build --release) or set "
            "ROADMAP_MONITOR_BIN" % path
        )
    return path


def run_cli(*args):
    done = subprocess.run([cli_binary(), *args], capture_output=True, text=True)
    if done.returncode != 0:
        raise AssertionError("roadmap-monitor %s: exit %d: %s" % (" ".join(args), done.returncode, done.stderr))
    return [json.loads(line) for line in done.stdout.splitlines() if line.strip()]


def grow(scene, n, seed, radius, first_id=0):
    """`n` valid configurations of `scene` (its own uniform draws) and the edges between
    those closer than `radius` that the scene's local planner connects, each new node to
    earlier ones: what a PRM with a radius rule would stream."""
    qs = scene.sample_witnesses(n, seed=seed)
    ids = np.arange(first_id, first_id + n, dtype=np.uint64)
    edges = []
    for j in range(1, n):
        near = np.nonzero(np.linalg.norm(qs[:j] - qs[j], axis=1) < radius)[0]
        edges.extend((int(ids[i]), int(ids[j])) for i in near if scene.visible(qs[i], qs[j]))
    return ids, qs, np.array(edges, dtype=np.uint64).reshape(-1, 2)


@pytest.fixture
def boxes():
    return rm.Scene("boxes-2d")


@pytest.fixture
def workdir(tmp_path):
    yield tmp_path
    shutil.rmtree(tmp_path, ignore_errors=True)
