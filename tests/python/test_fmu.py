"""The two FMUs and the SSP under FMPy (and OMSimulator where it can be installed).

The FMUs are built once per session by `spinal fmu build --out <tmp>` (which runs `cargo build --release` for the
two cdylibs). The in-process reference for the closed loop is `spinal-fmu-reference` (a workspace binary that
steps spinal_runner::ClosedLoop::step and prints every period under the FMU variable names), found next to the
`spinal` binary or built with cargo.
"""

import ctypes
import json
import math
import os
import shutil
import subprocess
import sys
import textwrap
import threading
from pathlib import Path

import numpy as np
import pytest

import fmpy  # noqa: E402  (pinned in requirements.txt: a missing FMPy is a failure, not a skip)
from fmpy import extract, read_model_description  # noqa: E402
from fmpy.fmi1 import FMICallException  # noqa: E402
from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE  # noqa: E402

from conftest import REPO, spinal_bin  # noqa: E402

sys.path.insert(0, str(REPO / "examples"))
import fmpy_closed_loop  # noqa: E402

H = 1e-3


@pytest.fixture(scope="session")
def fmu_dir(tmp_path_factory, spinal):
    out = tmp_path_factory.mktemp("fmu")
    spinal("fmu", "build", "--out", out, timeout=3000)
    for name in ("NeuralController.fmu", "QuadrupedPlant.fmu", "Quadruped.ssp"):
        assert (out / name).is_file(), name
    return out


@pytest.fixture(scope="session")
def controller_fmu(fmu_dir):
    return fmu_dir / "NeuralController.fmu"


@pytest.fixture(scope="session")
def plant_fmu(fmu_dir):
    return fmu_dir / "QuadrupedPlant.fmu"


def reference_bin():
    exe = spinal_bin().parent / "spinal-fmu-reference"
    if not exe.is_file():
        target = Path(os.environ.get("CARGO_TARGET_DIR", REPO / "target"))
        subprocess.run(["cargo", "build", "--release", "-p", "spinal-fmu-reference"], cwd=REPO, check=True)
        exe = target / "release" / "spinal-fmu-reference"
    return exe


# The directories `Logged` unzips into (45 MB each), removed after each test: FMPy's `extract` makes them under
# the system temp dir and nothing else removes them, so every run of the suite used to leave a dozen behind.
_UNZIPPED = []


@pytest.fixture(autouse=True)
def _remove_unzipped_fmus():
    yield
    while _UNZIPPED:
        shutil.rmtree(_UNZIPPED.pop(), ignore_errors=True)


class Logged:
    """An FMU2Slave with a logger that keeps the messages (and checks the instance name it is given)."""

    def __init__(self, path, name="inst"):
        self.md = read_model_description(str(path))
        self.dir = extract(str(path))
        _UNZIPPED.append(self.dir)
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=self.dir,
                             modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=name)
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.messages = []
        self.env_seen = []

        def log(env, instance, status, category, message):
            self.env_seen.append(env)
            self.messages.append((instance.decode(), status, category.decode(), message.decode()))

        self._logger = fmi2CallbackLoggerTYPE(log)
        cb = fmi2CallbackFunctions()
        cb.logger = self._logger
        cb.componentEnvironment = ctypes.c_void_p(0xC0FFEE)
        self.callbacks = cb

    def instantiate(self, logging_on=False):
        self.fmu.instantiate(callbacks=self.callbacks, loggingOn=logging_on)

    def init(self, params=None):
        self.instantiate()
        self.start(params)

    def start(self, params=None):
        """setupExperiment, parameters, initialization (after instantiate or reset)."""
        self.fmu.setupExperiment(startTime=0.0)
        for k, v in (params or {}).items():
            self.set(k, v)
        self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()

    def vr(self, name):
        return self.vars[name].valueReference

    def set(self, name, value):
        v = self.vars[name]
        f = {"Real": self.fmu.setReal, "Integer": self.fmu.setInteger, "Enumeration": self.fmu.setInteger,
             "Boolean": self.fmu.setBoolean, "String": self.fmu.setString}[v.type]
        f([v.valueReference], [value])

    def errors(self):
        return [m for (_, s, _, m) in self.messages if s >= 3]


# ------------------------------------------------------------------------------------------------------------
# 1. validation, each FMU alone
# ------------------------------------------------------------------------------------------------------------

@pytest.mark.parametrize("name", ["NeuralController", "QuadrupedPlant"])
def test_validate_fmu_finds_no_problem(fmu_dir, name):
    from fmpy.validation import validate_fmu
    problems = validate_fmu(str(fmu_dir / f"{name}.fmu"))
    assert problems == [], "\n".join(problems)


@pytest.mark.parametrize("name", ["NeuralController", "QuadrupedPlant"])
def test_archive_layout(fmu_dir, name):
    import zipfile
    with zipfile.ZipFile(fmu_dir / f"{name}.fmu") as z:
        names = set(z.namelist())
    assert {"modelDescription.xml", f"binaries/linux64/{name}.so", "documentation/index.html"} <= names
    md = read_model_description(str(fmu_dir / f"{name}.fmu"))
    assert md.variableNamingConvention == "structured"
    assert md.coSimulation.canHandleVariableCommunicationStepSize
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate
    assert md.generationDateAndTime.endswith("Z")


def test_plant_alone_with_zero_torque_falls_and_settles(plant_fmu):
    res = fmpy.simulate_fmu(str(plant_fmu), stop_time=2.0, step_size=H, output_interval=H,
                            output=["truth.position.z", "truth.linear_velocity.z", "lf.knee.angle"])
    z = res["truth.position.z"]
    vz = res["truth.linear_velocity.z"]
    assert np.all(np.isfinite(z)) and len(z) >= 2000
    assert z[-1] < z[0] - 1e-3, f"the trunk does not sink under zero torque: {z[0]} -> {z[-1]}"
    assert abs(vz[-1]) < 0.05, f"not settled: v_z = {vz[-1]}"
    assert np.ptp(z[-200:]) < 2e-3


def test_controller_alone_open_loop_on_recorded_sensors(plant_fmu, controller_fmu):
    rec = fmpy.simulate_fmu(str(plant_fmu), stop_time=0.5, step_size=H, output_interval=H)
    md = read_model_description(str(controller_fmu))
    inputs = [v.name for v in md.modelVariables if v.causality == "input" and v.name in rec.dtype.names]
    assert "lf.hip_pitch.angle" in inputs and "lf.foot_contact" in inputs
    signals = rec[["time", *inputs]]
    res = fmpy.simulate_fmu(str(controller_fmu), stop_time=0.5, step_size=H, output_interval=H, input=signals,
                            output=["lf.hip_pitch.torque", "rh.knee.torque", "lf.cpg.y", "lf.state"])
    tq = res["lf.hip_pitch.torque"]
    assert np.all(np.isfinite(tq)) and np.any(tq != 0.0)
    assert np.ptp(res["lf.cpg.y"]) > 0.0
    assert set(np.unique(res["lf.state"])) <= {1, 2, 3}


# ------------------------------------------------------------------------------------------------------------
# 2. FMU state: get/set and serialize across processes
# ------------------------------------------------------------------------------------------------------------

def test_get_step_set_step_reproduces_exactly(controller_fmu, plant_fmu):
    loop = fmpy_closed_loop.ClosedLoop(controller_fmu, plant_fmu, h=H)
    try:
        for _ in range(300):
            loop.step()
        states = (loop.ctl.fmu.getFMUstate(), loop.plant.fmu.getFMUstate())
        t = loop.t
        first = [loop.step() for _ in range(200)]
        loop.ctl.fmu.setFMUstate(states[0])
        loop.plant.fmu.setFMUstate(states[1])
        loop.t = t
        second = [loop.step() for _ in range(200)]
        assert first == second
        # The state is by value: it survives further steps and can be used again.
        loop.ctl.fmu.setFMUstate(states[0])
        loop.plant.fmu.setFMUstate(states[1])
        loop.t = t
        assert [loop.step() for _ in range(5)] == first[:5]
        loop.ctl.fmu.freeFMUstate(states[0])
        loop.plant.fmu.freeFMUstate(states[1])
    finally:
        loop.free()


def test_controller_state_get_set_and_serialize_reproduce_exactly(controller_fmu, plant_fmu):
    """The controller's FMU state alone (driven by recorded plant sensors): get -> step -> set -> step, and a
    serialized state restored into a second, fresh instance, both continue bit-identically."""
    loop = fmpy_closed_loop.ClosedLoop(controller_fmu, plant_fmu, h=H)
    try:
        recs = [loop.step() for _ in range(400)]
    finally:
        loop.free()
    a, b = Logged(controller_fmu, "a"), Logged(controller_fmu, "b")
    a.init()
    real = [n for n in recs[0]["sensors"] if a.vars[n].type == "Real"]
    boolean = [n for n in recs[0]["sensors"] if a.vars[n].type == "Boolean"]
    outs = [a.vr(n) for n in a.vars if a.vars[n].causality == "output" and a.vars[n].type == "Real"]

    def drive(f, k0, k1):
        out = []
        for k in range(k0, k1):
            f.fmu.setReal([f.vr(n) for n in real], [recs[k]["sensors"][n] for n in real])
            f.fmu.setBoolean([f.vr(n) for n in boolean], [recs[k]["sensors"][n] for n in boolean])
            f.fmu.doStep(recs[k]["t"], H)
            out.append(f.fmu.getReal(outs))
        return out

    drive(a, 0, 200)
    saved = a.fmu.getFMUstate()
    blob = bytes(a.fmu.serializeFMUstate(saved))
    first = drive(a, 200, 400)
    a.fmu.setFMUstate(saved)
    assert drive(a, 200, 400) == first
    b.instantiate()
    b.fmu.setFMUstate(b.fmu.deSerializeFMUstate(blob))
    assert drive(b, 200, 400) == first
    with pytest.raises(FMICallException):                  # a damaged buffer is rejected, not trusted
        b.fmu.deSerializeFMUstate(b"not a state" + blob[11:])
    a.fmu.freeInstance()
    b.fmu.freeInstance()


CROSS_PROCESS = textwrap.dedent("""
    import json, sys
    sys.path.insert(0, {examples!r})
    import fmpy_closed_loop
    mode, ctl, plant, blob, n1, n2 = sys.argv[1], sys.argv[2], sys.argv[3], sys.argv[4], int(sys.argv[5]), int(sys.argv[6])
    if mode == "save":
        loop = fmpy_closed_loop.ClosedLoop(ctl, plant, h=1e-3)
        for _ in range(n1):
            loop.step()
        a = loop.ctl.fmu.serializeFMUstate(loop.ctl.fmu.getFMUstate())
        b = loop.plant.fmu.serializeFMUstate(loop.plant.fmu.getFMUstate())
        json.dump({{"t": loop.t, "ctl": bytes(a).hex(), "plant": bytes(b).hex()}}, open(blob, "w"))
        loop.free()   # frees the instances and removes the directories the FMUs were unzipped into
    else:
        d = json.load(open(blob))
        from fmpy.fmi2 import FMU2Slave
        loop = fmpy_closed_loop.ClosedLoop.__new__(fmpy_closed_loop.ClosedLoop)
        # a fresh process: instantiate only, then restore the serialized states (machine state included)
        loop.h = 1e-3
        loop.ctl = fmpy_closed_loop.Slave(ctl, "controller")
        loop.plant = fmpy_closed_loop.Slave(plant, "plant")
        full = fmpy_closed_loop.ClosedLoop(ctl, plant, h=1e-3)   # only to reuse its wiring tables
        loop.sensor_real, loop.sensor_bool, loop.torques, loop.truth = full.sensor_real, full.sensor_bool, full.torques, full.truth
        loop.vr = full.vr
        full.free()
        for s, key in ((loop.ctl, "ctl"), (loop.plant, "plant")):
            s.fmu.instantiate()
            s.fmu.setFMUstate(s.fmu.deSerializeFMUstate(bytes.fromhex(d[key])))
        loop.t = d["t"]
        recs = [loop.step() for _ in range(n2)]
        json.dump(recs, open(blob + ".out", "w"))
        loop.free()
""")


def test_serialize_in_one_process_deserialize_in_another(tmp_path, controller_fmu, plant_fmu):
    n1, n2 = 250, 250
    unbroken = fmpy_closed_loop.run(controller_fmu, plant_fmu, duration=(n1 + n2) * H, h=H)
    script = tmp_path / "xproc.py"
    script.write_text(CROSS_PROCESS.format(examples=str(REPO / "examples")))
    blob = tmp_path / "state.json"
    for mode in ("save", "load"):
        subprocess.run([sys.executable, str(script), mode, str(controller_fmu), str(plant_fmu), str(blob),
                        str(n1), str(n2)], check=True, timeout=600)
    resumed = json.loads((tmp_path / "state.json.out").read_text())
    tail = json.loads(json.dumps(unbroken[n1:]))
    assert len(resumed) == n2
    assert resumed == tail


# ------------------------------------------------------------------------------------------------------------
# 3. bad calls: fmi2Error with a message, never a crash
# ------------------------------------------------------------------------------------------------------------

def expect_error(call):
    with pytest.raises(FMICallException) as e:
        call()
    assert e.value.status == 3, e.value


def test_illegal_call_sequences_return_error(controller_fmu):
    f = Logged(controller_fmu, "seq")
    f.instantiate()
    expect_error(lambda: f.fmu.doStep(0.0, H))                      # before initialization
    assert any("fmi2DoStep is not allowed in state 'instantiated'" in m for m in f.errors()), f.messages
    assert f.messages[-1][0] == "seq" and f.env_seen[-1] == 0xC0FFEE  # own name, caller's environment
    expect_error(lambda: f.fmu.exitInitializationMode())            # error state: nothing but reset/free/getters
    f.fmu.reset()
    f.fmu.setupExperiment(startTime=0.0)
    expect_error(lambda: f.fmu.exitInitializationMode())            # not in initialization mode
    f.fmu.reset()
    f.fmu.setupExperiment(startTime=0.0)
    f.fmu.enterInitializationMode()
    f.fmu.exitInitializationMode()
    expect_error(lambda: f.fmu.setupExperiment(startTime=0.0))      # after initialization
    f.fmu.reset()
    f.fmu.setupExperiment(startTime=0.0)
    f.fmu.enterInitializationMode()
    f.fmu.exitInitializationMode()
    expect_error(lambda: f.fmu.doStep(0.5, H))                      # wrong communication point
    assert any("currentCommunicationPoint 0.5" in m for m in f.errors())
    f.fmu.reset()
    f.fmu.setupExperiment(startTime=0.0)
    f.fmu.enterInitializationMode()
    f.fmu.exitInitializationMode()
    f.fmu.doStep(0.0, H)
    f.fmu.terminate()
    expect_error(lambda: f.fmu.doStep(H, H))                        # after terminate
    f.fmu.freeInstance()


def test_bad_values_and_unknown_references_return_error(controller_fmu, plant_fmu):
    c = Logged(controller_fmu, "vals")
    c.init()
    cases = [
        (lambda: c.fmu.setReal([c.vr("lf.hip_pitch.angle")], [float("nan")]), "lf.hip_pitch.angle"),
        (lambda: c.fmu.setReal([c.vr("gyro.x")], [float("inf")]), "gyro.x"),
        (lambda: c.fmu.getReal([999999]), "unknown value reference 999999"),
        (lambda: c.fmu.setReal([999999], [0.0]), "unknown value reference 999999"),
        (lambda: c.fmu.getReal([c.vr("lf.foot_contact")]), "is a Boolean, not a Real"),
        (lambda: c.fmu.setReal([c.vr("lf.hip_pitch.torque")], [1.0]), "lf.hip_pitch.torque"),
        (lambda: c.fmu.setReal([c.vr("control_period")], [0.01]), "control_period"),   # fixed after init
        (lambda: c.fmu.setReal([c.vr("params.cpg.oscillator.tau")], [-1.0]), "params.cpg.oscillator.tau"),
    ]
    # A parameter of another preset's layer (the default preset is a Matsuoka one: no phase oscillators).
    other = next(n for n in c.vars if n.startswith("params.phase."))
    cases.append((lambda: c.set(other, 1.0 if c.vars[other].type == "Real" else 1), other))
    for call, needle in cases:
        c.fmu.reset()
        c.start()
        expect_error(call)
        assert needle in c.errors()[-1], (needle, c.errors()[-1])
    # Out-of-range parameter before initialization.
    c.fmu.reset()
    expect_error(lambda: c.fmu.setReal([c.vr("control_period")], [1.0]))
    assert "control_period" in c.errors()[-1] and "outside" in c.errors()[-1]
    c.fmu.reset()
    expect_error(lambda: c.fmu.setInteger([c.vr("preset")], [99]))
    assert "preset" in c.errors()[-1]
    c.fmu.freeInstance()

    p = Logged(plant_fmu, "plant")
    p.instantiate()
    expect_error(lambda: p.fmu.setString([p.vr("scenario")], ["no/such/scenario.toml"]))
    assert "scenario" in p.errors()[-1]
    p.fmu.reset()
    p.start()
    expect_error(lambda: p.fmu.setReal([p.vr("lf.knee.torque")], [float("nan")]))
    assert "lf.knee.torque" in p.errors()[-1]
    p.fmu.freeInstance()


def test_an_error_loses_nothing_set_state_resumes(controller_fmu):
    """After fmi2Error the instance only accepts a restore (or reset); the restored run equals one without the
    bad call."""
    a, b = Logged(controller_fmu, "a"), Logged(controller_fmu, "b")
    for f in (a, b):
        f.init()
        f.set("lf.hip_pitch.angle", 0.2)
    saved = a.fmu.getFMUstate()
    expect_error(lambda: a.fmu.setReal([a.vr("lf.hip_pitch.angle")], [float("nan")]))
    expect_error(lambda: a.fmu.doStep(0.0, H))           # error state
    a.fmu.setFMUstate(saved)
    out = []
    for f in (a, b):
        t = 0.0
        for _ in range(20):
            f.fmu.doStep(t, H)
            t += H
        out.append(f.fmu.getReal([f.vr("lf.hip_pitch.torque"), f.vr("lf.cpg.y")]))
    assert out[0] == out[1]


def test_reset_restores_initial_state_and_time(controller_fmu):
    f = Logged(controller_fmu, "r")

    def run():
        f.fmu.setupExperiment(startTime=0.0)
        f.fmu.enterInitializationMode()
        f.fmu.exitInitializationMode()
        f.set("lf.hip_pitch.angle", 0.1)
        t, ys = 0.0, []
        for _ in range(50):
            f.fmu.doStep(t, H)
            t += H
            ys.append(f.fmu.getReal([f.vr("lf.cpg.y"), f.vr("lf.hip_pitch.torque")]))
        return ys

    f.instantiate()
    f.set("params.cpg.oscillator.tau", 0.07)
    first = run()
    f.fmu.reset()
    default = run()
    f.fmu.reset()
    assert run() == default and first != default    # reset = defaults again, from t = 0
    f.fmu.freeInstance()


def test_variable_communication_steps_by_sub_stepping(controller_fmu, plant_fmu):
    f = Logged(plant_fmu, "p")
    f.init()
    t = 0.0
    for h in (1e-3, 5e-4, 2.5e-3, 1e-2):
        f.fmu.doStep(t, h)
        t += h
    assert f.fmu.getRealStatus(2) == pytest.approx(t)   # fmi2LastSuccessfulTime
    f.fmu.freeInstance()
    c = Logged(controller_fmu, "c")
    c.init()
    c.fmu.doStep(0.0, 3.5e-3)    # four control periods of 0.875 ms
    assert math.isfinite(c.fmu.getReal([c.vr("lf.hip_pitch.torque")])[0])
    c.fmu.freeInstance()


def test_tunable_switch_mid_run_and_parallel_instances(controller_fmu):
    # Two instances in two threads, same inputs: same outputs (no shared state).
    results = {}

    def work(name):
        f = Logged(controller_fmu, name)
        f.init()
        f.set("lf.hip_pitch.angle", 0.3)
        t = 0.0
        for k in range(300):
            if k == 150:
                f.set("mechanisms.tonic_stretch_response", False)
            f.fmu.doStep(t, H)
            t += H
        results[name] = f.fmu.getReal([f.vr("lf.cpg.y"), f.vr("rf.cpg.y")])
        f.fmu.freeInstance()

    threads = [threading.Thread(target=work, args=(n,)) for n in ("t1", "t2")]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    assert results["t1"] == results["t2"]


# ------------------------------------------------------------------------------------------------------------
# 4. the closed loop under FMPy reproduces the in-process run
# ------------------------------------------------------------------------------------------------------------

def test_fmpy_closed_loop_reproduces_the_in_process_run(tmp_path, controller_fmu, plant_fmu):
    duration = 5.0
    ref_file = tmp_path / "reference.jsonl"
    subprocess.run([str(reference_bin()), "--duration", str(duration), "--out", str(ref_file)], check=True,
                   timeout=600)
    reference = [json.loads(line) for line in ref_file.read_text().splitlines()]
    fmu = fmpy_closed_loop.run(controller_fmu, plant_fmu, duration=duration, h=H)
    assert len(reference) == len(fmu) == int(round(duration / H))
    worst = {"sensors": 0.0, "torques": 0.0}
    for k, (r, f) in enumerate(zip(reference, fmu)):
        assert abs(r["t"] - f["t"]) <= 1e-12, (k, r["t"], f["t"])
        for group in ("sensors", "torques"):
            assert r[group].keys() == f[group].keys()
            for name, rv in r[group].items():
                err = abs(float(rv) - float(f[group][name]))
                worst[group] = max(worst[group], err)
                assert err <= 1e-9, f"period {k} (t = {r['t']}): {group} {name} {rv} vs {f[group][name]}"
    print(f"max |FMU - in-process| over {len(fmu)} periods: {worst}")


# ------------------------------------------------------------------------------------------------------------
# 5. the SSP
# ------------------------------------------------------------------------------------------------------------

def test_ssp_walks_in_fmpy(fmu_dir):
    """FMPy's own SSP master runs the packaged system for 5 s of the default course, and the robot walks. That master
    hands each FMU the other's outputs of the previous communication point, so the controller acts on sensors one
    period older than in the one schedule: the trot (the default preset) walks backward under that delay, the
    lateral-sequence walk does not, so the run adds the preset to the SSP's own parameter set."""
    from fmpy.ssp.simulation import simulate_ssp
    from fmpy.ssp.ssd import Parameter, read_ssv
    ssp = str(fmu_dir / "Quadruped.ssp")
    params = read_ssv(ssp, resource="resources/Quadruped.ssv")
    assert {p.name for p in params.parameters} == {"controller.control_period", "plant.internal_step"}
    description = read_model_description(str(fmu_dir / "NeuralController.fmu"))
    preset = next(v for v in description.modelVariables if v.name == "preset")
    walk = Parameter(name="controller.preset")
    walk.type = "Integer"
    walk.value = next(int(i.value) for i in preset.declaredType.items if i.name == "tekken2-walk")
    params.parameters.append(walk)
    res = simulate_ssp(ssp, stop_time=5.0, step_size=H, parameter_set=params)
    names = res.dtype.names
    assert "plant.truth.position.x" in names and "controller.lf.hip_pitch.torque" in names
    assert len(res) == 5000
    for n in names:
        if res[n].dtype.kind == "f":
            assert np.all(np.isfinite(res[n])), n
    x = res["plant.truth.position.x"]
    assert x[-1] - x[0] > 1.0, f"walked {x[-1] - x[0]:.3f} m in 5 s"
    trunk_height = res["plant.truth.position.z"]
    assert trunk_height.min() > 0.1, f"the trunk came down to {trunk_height.min():.3f} m"


def test_ssp_runs_in_omsimulator(fmu_dir, tmp_path):
    oms = pytest.importorskip("OMSimulator", reason="OMSimulator is not installable here (its PyPI package "
                              "downloads its binaries at build time from outside the package registry)")
    model = oms.importFile(str(fmu_dir / "Quadruped.ssp"))
    model.resultFile = str(tmp_path / "quadruped.mat")
    model.stopTime = 0.2
    model.fixedStepSize = H
    model.instantiate()
    model.initialize()
    model.simulate()
    model.terminate()
    model.delete()


def test_controller_fmu_trace_equals_the_in_process_trace(tmp_path, controller_fmu, plant_fmu, spinal):
    """The controller FMU's `trace_file` is an MCAP trace with the run recorder's channels; under the FMPy master it
    equals `spinal run` of the same scenario, checked by `spinal compare` itself."""
    duration = 1.0
    fmu_trace = tmp_path / "fmu.mcap"
    fmpy_closed_loop.run(controller_fmu, plant_fmu, duration=duration, h=H,
                         controller_parameters={"trace_file": str(fmu_trace)})
    scenario = (REPO / "scenarios" / "default.toml").read_text().replace("duration = 10.0", f"duration = {duration}")
    assert f"duration = {duration}" in scenario
    scenario_file = tmp_path / "short.toml"
    scenario_file.write_text(scenario)
    run_trace = tmp_path / "run.mcap"
    spinal("run", scenario_file, "--out", run_trace, "--gait-plot", tmp_path / "gait.svg")
    topics = [a for t in ("/sensors", "/commands", "/cpg", "/attitude") for a in ("--topic", t)]
    result = subprocess.run([str(spinal_bin()), "compare", str(run_trace), str(fmu_trace), *topics],
                            capture_output=True, text=True)
    assert result.returncode == 0, result.stdout + result.stderr
    assert "PASS" in result.stdout
