#!/usr/bin/env python3
"""Benchmark: the spinal plant step and ABA against MuJoCo's mj_step and Pinocchio's aba, side by side in one run.

    .venv/bin/python bench/plant_vs_peers.py [--robot tekken2] [--seconds 2.0]

The spinal figures come from `spinal plant bench --robot R --json`, which prints
{"internal_step": s, "plant_steps_per_s": x, "aba_per_s": y}: the Rust plant stepping the robot standing on its
four foot contacts at its internal step, and its ABA alone. The peers run here, in this process, on the same model:

- MuJoCo: the MJCF of `spinal plant mjcf` plus a ground plane, the timestep set to spinal's internal step, started
  from the standing pose. Its actuated joints get passive springs to the standing angles (MuJoCo's own joint
  stiffness, computed inside mj_step) so the robot keeps standing on its four toes without a Python-side
  controller; only the toe spheres may touch the floor. Timed with mj_step(m, d, nstep=N), so there is no Python
  call per step.
- Pinocchio: pin.aba on the free-flyer model of the same URDF, called from a Python loop (pinocchio has no batched
  ABA). The cost of the loop itself is measured separately with a trivial numpy call of the same shape, and the
  rate with that overhead subtracted is printed too, so the reader can judge.

Ratios > 1 mean spinal is faster. Ratios, not absolute numbers, are what carries between machines.
"""

import argparse
import json
import os
import platform
import subprocess
import sys
import time
import tomllib
import xml.etree.ElementTree as ET
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin

REPO = Path(__file__).resolve().parents[1]


def spinal_bin():
    return Path(os.environ.get("SPINAL_BIN", REPO / "target" / "release" / "spinal"))


def die(msg):
    print(f"plant_vs_peers: {msg}", file=sys.stderr)
    sys.exit(2)


def run_spinal(*args):
    exe = spinal_bin()
    if not exe.is_file():
        die(f"spinal binary not found at {exe}; build it (cargo build --release) or set SPINAL_BIN")
    proc = subprocess.run([str(exe), *args], capture_output=True, text=True)
    if proc.returncode != 0:
        die(f"`spinal {' '.join(args)}` failed (status {proc.returncode}); this benchmark needs that command.\n"
            f"{proc.stderr.strip()}")
    return proc.stdout


def machine():
    model, cores = platform.processor() or platform.machine(), os.cpu_count()
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True).stdout
        fields = dict(line.split(":", 1) for line in out.splitlines() if ":" in line)
        model = fields.get("Model name", model).strip()
        cores = fields.get("CPU(s)", cores)
        if isinstance(cores, str):
            cores = cores.strip()
    except FileNotFoundError:
        pass
    return f"{model}, {cores} logical CPUs, {platform.system()} {platform.release()}, Python {platform.python_version()}"


def load_extras(robot):
    with open(REPO / "plant" / "robots" / robot / f"{robot}.toml", "rb") as fh:
        return tomllib.load(fh)


def mujoco_model(robot, step, extras):
    root = ET.fromstring(run_spinal("plant", "mjcf", "--robot", robot))
    world = root.find("worldbody")
    if not any(g.get("type") == "plane" for g in world.iter("geom")):
        ET.SubElement(world, "geom", name="bench_floor", type="plane", size="0 0 1")
    m = mujoco.MjModel.from_xml_string(ET.tostring(root, encoding="unicode"))
    m.opt.timestep = step
    # Only the floor and the foot spheres collide: the benchmark is "standing on four foot contacts".
    feet = {c["name"] for c in extras["contact"] if c["role"] == "foot"}
    foot_geoms = []
    for g in range(m.ngeom):
        name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g) or ""
        if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_PLANE:
            m.geom_contype[g], m.geom_conaffinity[g] = 0, 1
        elif name in feet:
            m.geom_contype[g], m.geom_conaffinity[g] = 1, 0
            foot_geoms.append(g)
        else:
            m.geom_contype[g], m.geom_conaffinity[g] = 0, 0
    if len(foot_geoms) != len(feet):
        die(f"MJCF has {len(foot_geoms)} geoms named after the {len(feet)} foot contacts {sorted(feet)}")
    # Joint springs to the standing pose keep the robot up: MuJoCo computes them inside mj_step, so no Python
    # controller runs between steps. Passive joints keep the extras' springs (if the MJCF does not carry them).
    # (Driven joints appear in the extras too, for their rotor armature only: a spring is an entry with a stiffness.)
    springs = {j["name"]: j for j in extras["joint"] if "stiffness" in j}
    for j in range(m.njnt):
        if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE:
            continue
        name, dof = m.joint(j).name, m.jnt_dofadr[j]
        if name in springs:
            if m.jnt_stiffness[j] == 0.0:
                m.jnt_stiffness[j] = springs[name]["stiffness"]
                m.qpos_spring[m.jnt_qposadr[j]] = springs[name]["rest"]
        else:
            m.jnt_stiffness[j] = 100.0
            m.qpos_spring[m.jnt_qposadr[j]] = extras["standing_pose"].get(name, 0.0)
            m.dof_damping[dof] = max(m.dof_damping[dof], 1.0)
    return m


def standing_data(m, extras):
    d = mujoco.MjData(m)
    free = [j for j in range(m.njnt) if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE][0]
    adr = m.jnt_qposadr[free]
    d.qpos[adr:adr + 7] = [0.0, 0.0, extras["standing_height"], 1.0, 0.0, 0.0, 0.0]
    for name, value in extras["standing_pose"].items():
        d.qpos[m.jnt_qposadr[m.joint(name).id]] = value
    return d


def time_mujoco(m, d, seconds):
    mujoco.mj_step(m, d, nstep=max(1, int(0.5 / m.opt.timestep)))  # settle onto the contacts first
    contacts = d.ncon
    n = 1000
    while True:
        t0 = time.perf_counter()
        mujoco.mj_step(m, d, nstep=n)
        dt = time.perf_counter() - t0
        if dt > seconds or n > 1e9:
            break
        n = int(n * max(2.0, 1.2 * seconds / max(dt, 1e-9)))
    if not np.all(np.isfinite(d.qpos)):
        die("MuJoCo state became non-finite")
    return n / dt, contacts, float(d.qpos[2])


def time_pinocchio(robot, seconds):
    urdf = run_spinal("plant", "urdf", "--robot", robot).strip()
    model = pin.buildModelFromUrdf(urdf, pin.JointModelFreeFlyer())
    data = model.createData()
    rng = np.random.default_rng(0)
    q = pin.randomConfiguration(model, -np.ones(model.nq), np.ones(model.nq))
    v = rng.normal(size=model.nv)
    tau = np.concatenate([np.zeros(6), rng.normal(size=model.nv - 6)])
    out = np.zeros(model.nv)

    def loop(call, n):
        t0 = time.perf_counter()
        for _ in range(n):
            call(model, data, q, v, tau)
        return time.perf_counter() - t0

    def trivial(model_, data_, q_, v_, tau_):
        # Same call shape (a C function taking arrays) doing almost nothing.
        return np.copyto(out, v_)

    n = 1000
    while loop(pin.aba, n) < seconds / 4:
        n *= 4
    t_aba = min(loop(pin.aba, n) for _ in range(3)) / n
    t_loop = min(loop(trivial, n) for _ in range(3)) / n
    return 1.0 / t_aba, t_loop, max(t_aba - t_loop, 1e-12)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--robot", default="tekken2")
    ap.add_argument("--seconds", type=float, default=2.0, help="approximate timing duration per measurement")
    ap.add_argument("--json", action="store_true", help="also print the figures as one JSON object")
    args = ap.parse_args()

    text = run_spinal("plant", "bench", "--robot", args.robot, "--json")
    try:
        ours = json.loads(text)
        step, ours_steps, ours_aba = (float(ours[k]) for k in ("internal_step", "plant_steps_per_s", "aba_per_s"))
    except (json.JSONDecodeError, KeyError, TypeError, ValueError) as err:
        die(f"`spinal plant bench --json` printed {text[:200]!r}, expected internal_step, plant_steps_per_s, "
            f"aba_per_s ({err})")

    extras = load_extras(args.robot)
    m = mujoco_model(args.robot, step, extras)
    d = standing_data(m, extras)
    mj_rate, ncon, height = time_mujoco(m, d, args.seconds)
    pin_rate, t_loop, t_net = time_pinocchio(args.robot, args.seconds)

    print(f"machine:   {machine()}")
    print(f"versions:  mujoco {mujoco.__version__}, pinocchio {pin.__version__}, numpy {np.__version__}")
    print(f"model:     {args.robot}, internal step {step:g} s, MuJoCo integrator "
          f"{mujoco.mjtIntegrator(m.opt.integrator).name}, {ncon} contacts after settling "
          f"(base height {height:.4f} m, standing {extras['standing_height']:.4f} m)")
    print()
    print(f"{'':28s}{'per second':>14s}{'spinal / peer':>16s}")
    print(f"{'spinal plant step':28s}{ours_steps:14.4g}")
    print(f"{'MuJoCo mj_step (nstep)':28s}{mj_rate:14.4g}{ours_steps / mj_rate:16.2f}")
    print(f"{'spinal ABA':28s}{ours_aba:14.4g}")
    print(f"{'Pinocchio aba (Python loop)':28s}{pin_rate:14.4g}{ours_aba / pin_rate:16.2f}")
    print(f"{'  minus loop overhead':28s}{1.0 / t_net:14.4g}{ours_aba * t_net:16.2f}")
    print(f"(Python loop overhead with a trivial numpy call: {t_loop * 1e6:.2f} us per iteration; "
          f"pin.aba per call {1e6 / pin_rate:.2f} us)")
    if ncon != 4:
        print(f"note: MuJoCo had {ncon} active contacts, not 4", file=sys.stderr)
    if args.json:
        print(json.dumps(dict(robot=args.robot, internal_step=step, machine=machine(),
                              spinal_plant_steps_per_s=ours_steps, mujoco_steps_per_s=mj_rate,
                              spinal_aba_per_s=ours_aba, pinocchio_aba_per_s=pin_rate,
                              pinocchio_aba_net_per_s=1.0 / t_net, python_loop_overhead_s=t_loop,
                              mujoco_contacts=ncon)))


if __name__ == "__main__":
    main()
