"""Shared fixtures for the Python cross-checks of the spinal plant.

The tests compare the Rust plant (through the `spinal` command line) with Pinocchio and MuJoCo on the robot
descriptions in plant/robots/. The binary is taken from $SPINAL_BIN, default <repo>/target/release/spinal.
"""

import json
import os
import subprocess
import tomllib
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
ROBOTS_DIR = REPO / "plant" / "robots"
ROBOTS = ("tekken2", "tekken", "patrush", "patrush_running", "owaki")
LEGS = ("lf", "lh", "rf", "rh")

# Total masses from the papers (kg): seed 001 Fig. 3, seed 003 §2, seed 000 §3.1, seed 004 §2.
PAPER_MASS = {"tekken2": 4.3, "tekken": 3.1, "patrush": 4.8, "patrush_running": 4.8, "owaki": 1.6}


def expected_joint_order(robot):
    """The joint order Pinocchio gives (model.names[2:]), which is also the q/qd/tau order of `plant dynamics`.

    The URDF parser (urdfdom) orders a link's child joints by name and Pinocchio walks the tree depth first, so
    legs that hang from the same link come in LF, LH, RF, RH order. Owaki's hind legs hang from body_hind behind
    the spine joints, so its order is LF, RF, spine_roll, spine_yaw, LH, RH."""
    if robot in ("tekken2", "tekken"):
        return [f"{leg}_{j}" for leg in LEGS for j in ("hip_yaw", "hip_pitch", "knee", "ankle")]
    if robot == "patrush":
        return [f"{leg}_{j}" for leg in LEGS for j in ("hip_pitch", "knee", "ankle")]
    if robot == "patrush_running":
        return [f"{leg}_{j}" for leg in LEGS for j in ("hip_pitch", "knee", "extension", "ankle")]
    if robot == "owaki":
        leg = lambda p: [f"{p}_hip_pitch", f"{p}_hip_roll"]  # noqa: E731
        return leg("lf") + leg("rf") + ["spine_roll", "spine_yaw"] + leg("lh") + leg("rh")
    raise KeyError(robot)


def urdf_path(robot):
    return ROBOTS_DIR / robot / f"{robot}.urdf"


def load_extras(robot, file=None):
    with open(ROBOTS_DIR / robot / (file or f"{robot}.toml"), "rb") as fh:
        return tomllib.load(fh)


def spinal_bin():
    return Path(os.environ.get("SPINAL_BIN", REPO / "target" / "release" / "spinal"))


@pytest.fixture(scope="session")
def spinal():
    """Run `spinal ARGS...` and return stdout; fail clearly when the binary or the subcommand is missing."""
    exe = spinal_bin()
    if not exe.is_file() or not os.access(exe, os.X_OK):
        pytest.fail(f"spinal binary not found at {exe}: build it with `cargo build --release` "
                    f"or point SPINAL_BIN at it", pytrace=False)

    def run(*args, timeout=600):
        cmd = [str(exe), *map(str, args)]
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
        if proc.returncode != 0:
            pytest.fail(f"`{' '.join(cmd)}` exited with status {proc.returncode}\n"
                        f"stderr:\n{proc.stderr.strip()}\nstdout (first 2000 chars):\n{proc.stdout[:2000]}",
                        pytrace=False)
        return proc.stdout

    return run


def parse_json(text, what):
    try:
        return json.loads(text)
    except json.JSONDecodeError as err:
        pytest.fail(f"{what} did not print JSON ({err}); output began: {text[:300]!r}", pytrace=False)
