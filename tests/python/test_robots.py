"""The robot descriptions themselves (no spinal binary needed).

Checks the structural rules the Rust parser and the controller rely on, that Pinocchio and MuJoCo load each URDF
unchanged, that the extras file follows its format, and that the standing pose puts the toes under the hips at
`standing_height` (Pinocchio forward kinematics).
"""

import math
import subprocess
import sys
import xml.etree.ElementTree as ET

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from conftest import LEGS, PAPER_MASS, ROBOTS, ROBOTS_DIR, expected_joint_order, load_extras, urdf_path

EXTRAS_FILES = [(r, f"{r}.toml") for r in ROBOTS]

TOP_KEYS = {"name", "urdf", "base", "standing_height", "wsm_width", "stumble_ankle", "standing_pose", "joint", "contact",
            "imu"}
JOINT_KEYS = {"name", "stiffness", "rest", "actuated"}
ROTOR_KEYS = {"name", "armature"}
CONTACT_KEYS = {"name", "link", "position", "radius", "role"}
AXES = {"hip_yaw": "0 0 1", "hip_pitch": "0 -1 0", "knee": "0 -1 0", "ankle": "0 -1 0", "extension": "0 0 -1",
        "hip_roll": "1 0 0", "spine_roll": "1 0 0", "spine_yaw": "0 0 1"}


def ff_model(robot):
    return pin.buildModelFromUrdf(str(urdf_path(robot)), pin.JointModelFreeFlyer())


def test_generated_files_are_current():
    proc = subprocess.run([sys.executable, str(ROBOTS_DIR / "generate.py"), "--check"], capture_output=True,
                          text=True)
    assert proc.returncode == 0, proc.stderr


@pytest.mark.parametrize("robot", ROBOTS)
def test_urdf_structure(robot):
    root = ET.parse(urdf_path(robot)).getroot()
    links = {link.get("name"): link for link in root.findall("link")}
    assert not root.findall(".//mesh"), "no meshes"
    for name, link in links.items():
        inertial = link.find("inertial")
        assert inertial is not None, f"{name} has no <inertial>"
        mass = float(inertial.find("mass").get("value"))
        assert mass > 0, name
        i = inertial.find("inertia")
        tensor = np.array([[float(i.get("ixx")), float(i.get("ixy")), float(i.get("ixz"))],
                           [float(i.get("ixy")), float(i.get("iyy")), float(i.get("iyz"))],
                           [float(i.get("ixz")), float(i.get("iyz")), float(i.get("izz"))]])
        principal = np.linalg.eigvalsh(tensor)
        assert principal.min() > 0, f"{name}: inertia not positive definite"
        a, b, c = principal
        assert a + b >= c * (1 - 1e-12), f"{name}: triangle inequality"
    children = set()
    for joint in root.findall("joint"):
        name, kind = joint.get("name"), joint.get("type")
        assert kind in ("revolute", "prismatic"), f"{name}: type {kind} (no fixed/floating/planar joints)"
        limit = joint.find("limit")
        assert limit is not None and all(limit.get(k) is not None for k in ("lower", "upper", "effort", "velocity"))
        assert float(limit.get("lower")) < float(limit.get("upper")), name
        assert float(limit.get("effort")) > 0 and float(limit.get("velocity")) > 0, name
        assert joint.find("dynamics") is not None and joint.find("dynamics").get("damping") is not None, name
        suffix = name if name.startswith("spine") else name.split("_", 1)[1]
        assert joint.find("axis").get("xyz") == AXES[suffix], f"{name}: axis"
        assert (kind == "prismatic") == (suffix == "extension"), name
        children.add(joint.find("child").get("link"))
    roots = set(links) - children
    assert roots == {"body_front" if robot == "owaki" else "body"}
    # Link naming of the convention.
    parent_of = {j.find("child").get("link"): (j.get("name"), j.find("parent").get("link"))
                 for j in root.findall("joint")}
    for leg in LEGS:
        if robot in ("tekken2", "tekken"):
            chain = [("hip_yaw", "hip", "body"), ("hip_pitch", "thigh", f"{leg}_hip"),
                     ("knee", "shank", f"{leg}_thigh"), ("ankle", "foot", f"{leg}_shank")]
        elif robot == "patrush":
            chain = [("hip_pitch", "thigh", "body"), ("knee", "shank", f"{leg}_thigh"),
                     ("ankle", "foot", f"{leg}_shank")]
        elif robot == "patrush_running":
            chain = [("hip_pitch", "thigh", "body"), ("knee", "shank", f"{leg}_thigh"),
                     ("extension", "slider", f"{leg}_shank"), ("ankle", "foot", f"{leg}_slider")]
        else:
            trunk = "body_front" if leg.endswith("f") else "body_hind"
            chain = [("hip_pitch", "hip", trunk), ("hip_roll", "leg", f"{leg}_hip")]
        for joint, link, parent in chain:
            assert parent_of[f"{leg}_{link}"] == (f"{leg}_{joint}", parent)
    if robot == "owaki":
        assert parent_of["spine"] == ("spine_roll", "body_front")
        assert parent_of["body_hind"] == ("spine_yaw", "spine")


@pytest.mark.parametrize("robot", ROBOTS)
def test_pinocchio_loads_and_joint_order(robot):
    model = ff_model(robot)
    assert list(model.names[2:]) == expected_joint_order(robot)
    assert model.nv == 6 + len(expected_joint_order(robot))
    total = sum(inertia.mass for inertia in model.inertias)
    assert total == pytest.approx(PAPER_MASS[robot], abs=1e-9)


@pytest.mark.parametrize("robot", ROBOTS)
def test_mujoco_loads_urdf_unchanged(robot):
    # MuJoCo welds the URDF root to the world, so it reports the joints but not the root's mass.
    model = mujoco.MjModel.from_xml_path(str(urdf_path(robot)))
    assert model.njnt == len(expected_joint_order(robot))
    assert {model.joint(i).name for i in range(model.njnt)} == set(expected_joint_order(robot))


@pytest.mark.parametrize("robot,file", EXTRAS_FILES)
def test_extras_format(robot, file):
    extras = load_extras(robot, file)
    assert set(extras) <= TOP_KEYS, f"unknown keys {set(extras) - TOP_KEYS}"
    assert extras["urdf"] == f"{robot}.urdf"
    assert extras["base"] == ("planar" if robot.startswith("patrush") else "floating")
    assert isinstance(extras["standing_height"], float) and extras["standing_height"] > 0
    if robot == "tekken2":
        # Seed 001 eq. 3 normalizes the WSM by "the body width of Tekken2 (135 mm)": the trunk's, narrower than the
        # hips on their brackets outside it.
        assert extras["wsm_width"] == 0.135
        # Seed 001 §2: it reads a stumble from the passive ankle's encoder, "zeta > 5 degrees"; it has no toe switch.
        assert extras["stumble_ankle"] == pytest.approx(math.radians(5.0), abs=1e-12)
    else:
        assert "wsm_width" not in extras
        assert "stumble_ankle" not in extras
    model = ff_model(robot)
    names = list(model.names[2:])
    link_names = {f.name for f in model.frames if f.type == pin.FrameType.BODY}
    for joint, value in extras["standing_pose"].items():
        assert joint in names, joint
        j = model.getJointId(joint)
        lo, hi = model.lowerPositionLimit[model.idx_qs[j]], model.upperPositionLimit[model.idx_qs[j]]
        assert isinstance(value, float) and lo <= value <= hi, joint
    springs = [j for j in extras["joint"] if "armature" not in j]
    rotors = [j for j in extras["joint"] if "armature" in j]
    for spring in springs:
        assert set(spring) == JOINT_KEYS and spring["name"] in names
        assert isinstance(spring["stiffness"], float) and spring["stiffness"] >= 0
        assert isinstance(spring["rest"], float) and spring["actuated"] is False
    # Reflected rotor inertias sit on actuated joints only, each joint once, with a positive value.
    for rotor in rotors:
        assert set(rotor) == ROTOR_KEYS and rotor["name"] in names
        assert isinstance(rotor["armature"], float) and 0 < rotor["armature"] < 1e-2
    assert len({r["name"] for r in rotors}) == len(rotors)
    assert not {r["name"] for r in rotors} & {s["name"] for s in springs}
    if robot in ("tekken", "tekken2"):
        assert {r["name"] for r in rotors} == {f"{leg}_{j}" for leg in LEGS for j in ("hip_yaw", "hip_pitch", "knee")}
    passive = {s["name"] for s in springs}
    expected_passive = ({"spine_roll", "spine_yaw"} if robot == "owaki" else {f"{leg}_ankle" for leg in LEGS})
    if robot == "patrush_running":
        # Seed 000 §4.1: the leg springs of the running Patrush.
        expected_passive |= {f"{leg}_extension" for leg in LEGS}
    assert passive == expected_passive
    seen = set()
    roles = {"foot": 0, "knee": 0, "body": 0}
    for contact in extras["contact"]:
        assert set(contact) == CONTACT_KEYS
        assert contact["name"] not in seen
        seen.add(contact["name"])
        assert contact["link"] in link_names, contact["link"]
        assert len(contact["position"]) == 3 and all(isinstance(x, float) for x in contact["position"])
        assert contact["radius"] > 0
        roles[contact["role"]] += 1
    trunks = 2 if robot == "owaki" else 1
    knees = 0 if robot == "owaki" else 4  # Owaki's rigid legs have no knee to touch the ground with
    assert roles == {"foot": 4, "knee": knees, "body": 4 * trunks}
    assert set(extras["imu"]) == {"link"} and extras["imu"]["link"] in link_names


def standing_configuration(model, extras):
    q = pin.neutral(model)
    q[2] = extras["standing_height"]
    for joint, value in extras["standing_pose"].items():
        q[model.idx_qs[model.getJointId(joint)]] = value
    return q


@pytest.mark.parametrize("robot", ROBOTS)
def test_standing_pose_puts_toes_under_hips(robot):
    model = ff_model(robot)
    data = model.createData()
    extras = load_extras(robot)
    q = standing_configuration(model, extras)
    pin.framesForwardKinematics(model, data, q)

    def world(contact):
        frame = data.oMf[model.getFrameId(contact["link"], pin.FrameType.BODY)]
        return frame.act(np.array(contact["position"]))

    for contact in extras["contact"]:
        p = world(contact)
        bottom = p[2] - contact["radius"]
        if contact["role"] == "foot":
            assert bottom == pytest.approx(0.0, abs=1e-9), f"{contact['name']} not touching the ground"
            leg = contact["name"].split("_")[0]
            hip = data.oMi[model.getJointId(f"{leg}_hip_pitch")].translation
            assert p[:2] == pytest.approx(hip[:2], abs=1e-9), f"{contact['name']} not under its hip"
        else:
            assert bottom > 0.005, f"{contact['name']} is within 5 mm of the ground in the standing pose"
