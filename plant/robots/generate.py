#!/usr/bin/env python3
"""Generate the robot descriptions under plant/robots/<robot>/ from the parameters below.

The URDF and TOML files are committed; this script is the single place where their numbers are chosen, so the
geometry, the mass budget and the standing pose stay consistent with each other. Run it after changing a number
(`python3 plant/robots/generate.py`), then `python3 plant/robots/generate.py --check` verifies the committed files
are current. It needs only the standard library; tests/python/test_robots.py cross-checks the standing pose with
Pinocchio's forward kinematics.

Every number here is listed in docs/provenance.md with its source (paper, section) or the reason it was chosen.
"""

import math
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
LEGS = ("lf", "lh", "rf", "rh")  # the papers' legs 1..4
FORE = {"lf": 1.0, "lh": -1.0, "rf": 1.0, "rh": -1.0}  # +x for fore legs
SIDE = {"lf": 1.0, "lh": 1.0, "rf": -1.0, "rh": -1.0}  # +y for left legs
PITCH_AXIS = "0 -1 0"  # positive angle moves the toe forward (components/msgs/src/lib.rs)


# ---------------------------------------------------------------------------------------------------------------
# Inertia of simple solids about their own centre of mass, principal axes along the link frame.


def box_inertia(m, sx, sy, sz):
    return (m * (sy * sy + sz * sz) / 12.0, m * (sx * sx + sz * sz) / 12.0, m * (sx * sx + sy * sy) / 12.0)


def cylinder_z_inertia(m, r, h):
    """Solid cylinder with its axis along z (a leg segment)."""
    i = m * (3.0 * r * r + h * h) / 12.0
    return (i, i, 0.5 * m * r * r)


# ---------------------------------------------------------------------------------------------------------------
# Robot parameters. Lengths in m, masses in kg, torques in N m (forces in N), rates in rad/s (m/s).

TEKKEN2 = dict(
    name="tekken2",
    kind="tekken",
    title="Tekken2 (Kimura, Fukuoka, Cohen 2007, seed 001)",
    body=dict(size=(0.30, 0.135, 0.07), mass=2.38),  # trunk with batteries, PC, drivers and the hip-yaw motors
    # Hip yaw axes: +-x from the centre; +-y through the hip brackets, which sit outside the 135 mm trunk as on
    # Tekken-type legs (the hip-pitch motor beside the trunk): half the trunk plus half the 40 mm bracket.
    hip_xy=(0.12, 0.0675 + 0.02),
    wsm_by_trunk=True,  # seed 001 eq. 3: WSM "normalized using the body width of Tekken2 (135 mm)", the trunk's
    # Seed 001 §2: the ankle's encoder tells stance, swing in the air and "stumble on an obstacle (zeta > 5 degrees)";
    # Tekken2 has no toe switch.
    stumble_ankle=math.radians(5.0),
    hip_z=-0.035,  # hip yaw joint at the underside of the trunk box
    hip=dict(drop=0.02, mass=0.16, size=(0.04, 0.04, 0.03)),  # bracket carrying the hip-pitch motor
    thigh=dict(length=0.111, mass=0.20, radius=0.015, com=0.35),  # knee motor sits near the hip
    shank=dict(length=0.111, mass=0.08, radius=0.01),
    foot=dict(length=0.03, mass=0.04, radius=0.008),
    toe_radius=0.01,
    knee_contact_radius=0.012,
    corner_radius=0.01,
    stance_knee=0.61,  # seed 003 Table 1: knee desired angle in state C
    limits=dict(
        hip_yaw=(-0.5, 0.5, 1.0, 10.0),  # lower, upper, effort, velocity
        hip_pitch=(-1.4, 1.0, 4.0, 15.0),
        knee=(-0.1, 2.2, 5.6, 12.0),  # the hip's 23 W motor behind gear 28 instead of 20 (seed 001 §2): x 1.4
        ankle=(-0.5, 0.5, 1.0, 30.0),  # passive: mechanical range, nominal effort
    ),
    damping=dict(hip_yaw=0.02, hip_pitch=0.01, knee=0.01, ankle=0.005),
    ankle_spring=dict(stiffness=2.0, rest=0.0),
    # Reflected rotor inertia J_rotor * N^2 (kg m^2): seed 001 §2 gives the motors (23 W, 23 W, 8 W) and the gear
    # ratios (20, 28, 18); the rotor inertias are catalogue figures of motors of that class (1.08e-6 kg m^2 for
    # 20-25 W, 1.0e-7 for 8 W). The rotors dominate the knee's inertia and keep the 1 kHz PD loop from ringing.
    armature=dict(hip_yaw=1.0e-7 * 18**2, hip_pitch=1.08e-6 * 20**2, knee=1.08e-6 * 28**2),
)

TEKKEN = dict(
    name="tekken",
    kind="tekken",
    title="Tekken (Fukuoka, Kimura 2009, seed 003)",
    body=dict(size=(0.28, 0.12, 0.06), mass=1.66),
    # Hip yaw axes at y = +-(0.06 + 0.035 / 2): the hip-pitch motor bracket of a Tekken-type leg hangs outside the
    # trunk, so the leg's plane (the yaw axis through the bracket's centre) lies half a bracket width outside the
    # 0.12 m trunk's side (docs/provenance.md). Until issue 7 the axes sat on the trunk's side, +-0.06.
    hip_xy=(0.11, 0.06 + 0.035 / 2),
    hip_z=-0.03,
    hip=dict(drop=0.018, mass=0.12, size=(0.035, 0.035, 0.025)),
    thigh=dict(length=0.099, mass=0.15, radius=0.013, com=0.35),
    shank=dict(length=0.099, mass=0.06, radius=0.009),
    foot=dict(length=0.025, mass=0.03, radius=0.007),
    toe_radius=0.008,
    knee_contact_radius=0.01,
    corner_radius=0.01,
    stance_knee=0.61,
    limits=dict(
        hip_yaw=(-0.5, 0.5, 1.0, 10.0),
        hip_pitch=(-1.4, 1.0, 3.0, 15.0),
        knee=(-0.1, 2.2, 3.6, 12.0),
        ankle=(-0.5, 0.5, 1.0, 30.0),
    ),
    damping=dict(hip_yaw=0.02, hip_pitch=0.01, knee=0.01, ankle=0.004),
    ankle_spring=dict(stiffness=1.5, rest=0.0),
    # Reflected rotor inertia J_rotor * N^2 (kg m^2): seed 003 §2 gives Tekken's motors (20 W hip pitch and knee,
    # 5 W hip yaw) and the hip pitch and knee gears (15.6, 18.8); the rotor is Tekken2's 20-25 W catalogue figure.
    # The hip yaw gear is not given: Tekken2's 5-8 W motor class and gear 18 stand in for it.
    armature=dict(hip_yaw=1.0e-7 * 18**2, hip_pitch=1.08e-6 * 15.6**2, knee=1.08e-6 * 18.8**2),
)

# Patrush's joint motors (seed 000 names DC servo motors only): see the damping and armature below.
PATRUSH_KT, PATRUSH_R, PATRUSH_ROTOR = 0.0234, 2.3, 1.08e-6  # N m/A, ohm, kg m^2
PATRUSH_HIP_GEAR, PATRUSH_KNEE_GEAR = 80, 28
# Coulomb friction of motor and gearhead referred to the motor shaft, N m: the motor's no-load current (~40 mA for a
# 20 W coreless motor) times k_t is ~1 mN m, a planetary gearhead's no-load drag about as much again
# (docs/provenance.md). At the joint it would be N times that: 0.16 N m at the hip (2.7 % of the 6 N m stall torque).
# Not applied: with it patrush-trot loses E3 and E9 and no gain set searched on it holds the four walking rows
# (components/NOTEBOOK.md, "patrush-trot's posture"). To measure it, give PATRUSH
# friction=dict(hip_pitch=PATRUSH_SHAFT_FRICTION * PATRUSH_HIP_GEAR, knee=PATRUSH_SHAFT_FRICTION * PATRUSH_KNEE_GEAR).
PATRUSH_SHAFT_FRICTION = 2.0e-3

PATRUSH = dict(
    name="patrush",
    kind="patrush",
    title="Patrush (Kimura, Sakurama, Akiyama 1999, seed 000; Kimura, Fukuoka, Nakamura 1999, seed 002)",
    body=dict(size=(0.36, 0.16, 0.06), mass=2.80),
    hip_xy=(0.15, 0.10),  # legs outside the 0.16 m trunk: 0.24 m overall width with the legs
    hip_z=0.0,  # hip pitch axes through the trunk centre
    thigh=dict(length=0.13, mass=0.26, radius=0.018, com=0.35),  # knee motor near the hip
    shank=dict(length=0.12, mass=0.14, radius=0.012),
    foot=dict(length=0.04, mass=0.10, radius=0.01),  # foot carrying the sole and toe micro-switches
    toe_radius=0.01,
    knee_contact_radius=0.015,
    corner_radius=0.012,
    stance_knee=0.052,  # seed 000 §3.1: knee held at 3 deg in the supporting phase
    limits=dict(
        hip_pitch=(-1.2, 1.2, 6.0, 12.0),
        knee=(-0.1, 2.0, 6.0, 12.0),
        ankle=(-0.6, 0.6, 2.0, 30.0),
    ),
    # Seed 000 §2.3: the oscillator's torque "is output to a DC servo motor", i.e. as a voltage: the motor's
    # back-EMF then damps the joint by k_t^2 N^2 / R, and its rotor adds J N^2 to the joint's inertia. Neither the
    # motor nor the gears are given: a 20 W coreless motor (k_t 0.0234 N m/A, R 2.3 ohm, rotor 1.08e-6 kg m^2,
    # Tekken2's 20-25 W class) behind gear 80 at the hip and 28 at the knee is assumed (docs/provenance.md). With
    # gear 28 at the hip (0.19 N m s/rad) the oscillator torque, an open torque on the hip, swung the legs into
    # their +-1.2 rad stops; with 80 (1.52 N m s/rad) a swing's torque moves the leg by tenths of a radian
    # (components/NOTEBOOK.md, Closed loop on the plant). The knee is a PD servo and keeps gear 28. The ankle is
    # passive: friction only.
    damping=dict(hip_pitch=PATRUSH_KT**2 * PATRUSH_HIP_GEAR**2 / PATRUSH_R,
                 knee=PATRUSH_KT**2 * PATRUSH_KNEE_GEAR**2 / PATRUSH_R, ankle=0.01),
    ankle_spring=dict(stiffness=3.0, rest=0.0),
    armature=dict(hip_pitch=PATRUSH_ROTOR * PATRUSH_HIP_GEAR**2, knee=PATRUSH_ROTOR * PATRUSH_KNEE_GEAR**2),
)

# Seed 000 §4.1: for running, "two springs were attached between the lower limb and the long foot", a hard
# extensible one that absorbs the landing and gives the energy back, and a soft one that keeps the ankle's angle in
# the air; the knees are held at 90 deg in both phases (§2.3). Modelled as a passive prismatic joint along the shank
# just above the (still passive, soft) ankle. The paper gives no stiffness, but its landing period, half the
# spring-mass eigenperiod, is 0.17 s (§4.2): four legs in a pronk then carry k = m (pi / 0.17)^2 = 1640 N/m
# vertically, 410 N/m each; the shank stands 0.68 rad off the vertical in the running stance (knee 90 deg, toe under
# the hip), so along the shank k = 410 / cos^2(0.68) = 680 N/m.
PATRUSH_RUNNING = dict(
    PATRUSH,
    name="patrush_running",
    title="Patrush with the leg springs for running (Kimura, Sakurama, Akiyama 1999, seed 000 §4.1)",
    foot=dict(length=0.04, mass=0.08, radius=0.01),  # 0.02 kg of the foot goes to the spring's slider
    stance_knee=math.pi / 2,  # seed 000 §2.3: knees at 90 deg in both phases when running
    limits=dict(PATRUSH["limits"], extension=(-0.05, 0.0, 100.0, 5.0)),  # m: compresses by up to 5 cm; N
    # The running robot keeps the motor model it was tuned with (gear 28 on both joints, damping rounded to 0.19)
    # until E4/E5 are searched again on the walking robot's hip gear.
    damping=dict(hip_pitch=0.19, knee=0.19, ankle=0.01,
                 extension=2.0),  # N s/m: damping ratio 0.03, the spring "reuses" the energy
    armature=dict(hip_pitch=PATRUSH_ROTOR * PATRUSH_KNEE_GEAR**2, knee=PATRUSH_ROTOR * PATRUSH_KNEE_GEAR**2),
    leg_spring=dict(stiffness=680.0, rest=0.0, slider_mass=0.02),  # N/m along the shank, m, kg
)

OWAKI = dict(
    name="owaki",
    kind="owaki",
    title="Owaki et al. 2013 minimal quadruped (seed 004)",
    segment=dict(size=(0.14, 0.12, 0.04), mass=0.53),  # each backbone segment: 0.28 m backbone in two halves
    spine=dict(mass=0.02, size=(0.02, 0.04, 0.02)),  # backbone joint block between the two roll/yaw springs
    hip_x_front=0.05,  # fore hip pitch axes, from the centre of the front segment
    hip_x_hind=-0.12,  # hind hip pitch axes, from the spine joint (which is the hind segment's origin)
    hip_y=0.08,  # a 0.16 m track (the paper gives none): at 0.12 m the robot rolled over its lateral support pairs
    hip_z=-0.02,  # at the underside of the segment
    # The two servos (App. A.2): servo 1 on the trunk swings the hip bracket about the pitch axis, servo 2 on the
    # bracket swings the leg about the roll axis through the same point. The bracket carries both servos' mass.
    hip=dict(mass=0.10, size=(0.03, 0.04, 0.04), com=-0.02),
    leg=dict(length=0.15, mass=0.03, radius=0.006),  # rigid rod from the hip axes to the FSR foot pad's centre
    toe_radius=0.01,
    corner_radius=0.01,
    limits=dict(
        hip_pitch=(-0.8, 0.8, 1.4, 7.0),
        hip_roll=(-0.8, 0.8, 1.4, 7.0),
        spine_roll=(-0.5, 0.5, 5.0, 20.0),
        spine_yaw=(-0.5, 0.5, 5.0, 20.0),
    ),
    damping=dict(hip_pitch=0.01, hip_roll=0.01, spine_roll=0.02, spine_yaw=0.02),
    # Stiff enough that the trunk rolls as one body on three legs: at 2.0 / 1.0 N m/rad each segment stood on its
    # own pair of legs, tipped toward a swing leg, and kept its foot loaded; at 10 / 5, while the trunk tipped onto
    # the fore swing corner, the hind swing foot dragged at both ends of its swing and E22's feet lagged the
    # oscillators; at 25 / 25 the trunk tips as one piece and lifts it clear (docs/provenance.md).
    springs=dict(spine_roll=(25.0, 0.0), spine_yaw=(25.0, 0.0)),
)

ROBOTS = (TEKKEN2, TEKKEN, PATRUSH, PATRUSH_RUNNING, OWAKI)


# ---------------------------------------------------------------------------------------------------------------
# URDF writing


def f(x):
    """Compact, exact-enough number formatting (1e-12 relative is plenty for these models)."""
    if x == 0.0:
        return "0"
    s = f"{x:.12g}"
    # TOML distinguishes integers from floats and the Rust side reads f64: always write a float literal.
    if not any(c in s for c in ".en"):
        s += ".0"
    return s


def vec(v):
    return " ".join(f(x) for x in v)


class Urdf:
    def __init__(self, name, comment):
        self.lines = ['<?xml version="1.0"?>', f"<!-- {comment} -->",
                      "<!-- Generated by plant/robots/generate.py; numbers and sources in docs/provenance.md. -->",
                      f'<robot name="{name}">']
        self.mass = 0.0

    def link(self, name, mass, com, inertia, visual=None):
        ixx, iyy, izz = inertia
        # Positive definite and triangle inequality: MuJoCo and Pinocchio reject anything else.
        assert mass > 0 and min(inertia) > 0, name
        assert ixx + iyy >= izz and iyy + izz >= ixx and izz + ixx >= iyy, name
        self.mass += mass
        self.lines.append(f'  <link name="{name}">')
        self.lines.append("    <inertial>")
        self.lines.append(f'      <origin xyz="{vec(com)}" rpy="0 0 0"/>')
        self.lines.append(f'      <mass value="{f(mass)}"/>')
        self.lines.append(f'      <inertia ixx="{f(ixx)}" ixy="0" ixz="0" iyy="{f(iyy)}" iyz="0" izz="{f(izz)}"/>')
        self.lines.append("    </inertial>")
        if visual is not None:
            origin, geom = visual
            self.lines.append("    <visual>")
            self.lines.append(f'      <origin xyz="{vec(origin)}" rpy="0 0 0"/>')
            self.lines.append(f"      <geometry>{geom}</geometry>")
            self.lines.append("    </visual>")
        self.lines.append("  </link>")

    def joint(self, name, kind, parent, child, origin, axis, limit, damping, friction=0.0):
        lower, upper, effort, velocity = limit
        self.lines.append(f'  <joint name="{name}" type="{kind}">')
        self.lines.append(f'    <parent link="{parent}"/>')
        self.lines.append(f'    <child link="{child}"/>')
        self.lines.append(f'    <origin xyz="{vec(origin)}" rpy="0 0 0"/>')
        self.lines.append(f'    <axis xyz="{axis}"/>')
        self.lines.append(
            f'    <limit lower="{f(lower)}" upper="{f(upper)}" effort="{f(effort)}" velocity="{f(velocity)}"/>')
        self.lines.append(f'    <dynamics damping="{f(damping)}" friction="{f(friction) if friction else 0}"/>')
        self.lines.append("  </joint>")

    def text(self):
        return "\n".join(self.lines + ["</robot>", ""])


def box_geom(size):
    return f'<box size="{vec(size)}"/>'


def cyl_geom(r, h):
    return f'<cylinder radius="{f(r)}" length="{f(h)}"/>'


# ---------------------------------------------------------------------------------------------------------------
# Planar leg kinematics (sagittal plane, x forward, z up), used for the standing pose.


def toe_offset(l1, l2_plus_foot, theta, phi, zeta=0.0):
    """Toe-sphere centre relative to the hip pitch axis for hip theta, knee phi, ankle zeta (toe-forward positive).

    A rotation by a about -y maps (0, 0, -l) to (l sin a, 0, -l cos a)."""
    x = l1 * math.sin(theta) + l2_plus_foot * math.sin(theta + phi + zeta)
    z = -l1 * math.cos(theta) - l2_plus_foot * math.cos(theta + phi + zeta)
    return x, z


def hip_for_toe_under_hip(l1, l2, l3, phi):
    """Hip angle that puts the toe (ankle at 0) straight under the hip pitch axis for knee angle phi."""
    # l1 sin(t) + (l2 + l3) sin(t + phi) = 0  ->  tan(t) = -(l2+l3) sin(phi) / (l1 + (l2+l3) cos(phi))
    b = l2 + l3
    return math.atan2(-b * math.sin(phi), l1 + b * math.cos(phi))


# ---------------------------------------------------------------------------------------------------------------
# Tekken-type legs (Tekken, Tekken2) and Patrush (same chain without hip yaw)


def build_legged(p):
    has_yaw = p["kind"] == "tekken"
    u = Urdf(p["name"], p["title"])
    bx, by, bz = p["body"]["size"]
    u.link("body", p["body"]["mass"], (0, 0, 0), box_inertia(p["body"]["mass"], bx, by, bz),
           (( 0, 0, 0), box_geom(p["body"]["size"])))
    hx, hy = p["hip_xy"]
    th, sh, ft = p["thigh"], p["shank"], p["foot"]
    lim, damp = p["limits"], p["damping"]
    fric = p.get("friction", {})
    for leg in LEGS:
        origin = (FORE[leg] * hx, SIDE[leg] * hy, p["hip_z"])
        pitch_parent = "body"
        if has_yaw:
            hp = p["hip"]
            u.joint(f"{leg}_hip_yaw", "revolute", "body", f"{leg}_hip", origin, "0 0 1", lim["hip_yaw"],
                    damp["hip_yaw"])
            u.link(f"{leg}_hip", hp["mass"], (0, 0, -hp["drop"] / 2), box_inertia(hp["mass"], *hp["size"]),
                   ((0, 0, -hp["drop"] / 2), box_geom(hp["size"])))
            pitch_parent = f"{leg}_hip"
            origin = (0, 0, -hp["drop"])
        u.joint(f"{leg}_hip_pitch", "revolute", pitch_parent, f"{leg}_thigh", origin, PITCH_AXIS,
                lim["hip_pitch"], damp["hip_pitch"], fric.get("hip_pitch", 0.0))
        l1 = th["length"]
        u.link(f"{leg}_thigh", th["mass"], (0, 0, -th["com"] * l1), cylinder_z_inertia(th["mass"], th["radius"], l1),
               ((0, 0, -l1 / 2), cyl_geom(th["radius"], l1)))
        u.joint(f"{leg}_knee", "revolute", f"{leg}_thigh", f"{leg}_shank", (0, 0, -l1), PITCH_AXIS, lim["knee"],
                damp["knee"], fric.get("knee", 0.0))
        l2 = sh["length"]
        u.link(f"{leg}_shank", sh["mass"], (0, 0, -l2 / 2), cylinder_z_inertia(sh["mass"], sh["radius"], l2),
               ((0, 0, -l2 / 2), cyl_geom(sh["radius"], l2)))
        ankle_parent, ankle_origin = f"{leg}_shank", (0, 0, -l2)
        if "leg_spring" in p:
            ms = p["leg_spring"]["slider_mass"]
            u.joint(f"{leg}_extension", "prismatic", f"{leg}_shank", f"{leg}_slider", (0, 0, -l2), "0 0 -1",
                    lim["extension"], damp["extension"])
            u.link(f"{leg}_slider", ms, (0, 0, 0), cylinder_z_inertia(ms, sh["radius"], 0.01))
            ankle_parent, ankle_origin = f"{leg}_slider", (0, 0, 0)
        u.joint(f"{leg}_ankle", "revolute", ankle_parent, f"{leg}_foot", ankle_origin, PITCH_AXIS, lim["ankle"],
                damp["ankle"])
        l3 = ft["length"]
        u.link(f"{leg}_foot", ft["mass"], (0, 0, -l3 / 2), cylinder_z_inertia(ft["mass"], ft["radius"], l3),
               ((0, 0, -l3 / 2), cyl_geom(ft["radius"], l3)))

    # Standing pose: stance knee angle from the paper, hip angle that puts the toe under the hip, ankle at rest.
    phi = p["stance_knee"]
    theta = hip_for_toe_under_hip(l1, l2, ft["length"], phi)
    x, z = toe_offset(l1, l2 + ft["length"], theta, phi)
    assert abs(x) < 1e-12
    hip_pitch_z = p["hip_z"] - (p["hip"]["drop"] if has_yaw else 0.0)
    standing_height = -(hip_pitch_z + z) + p["toe_radius"]
    pose = {}
    for leg in LEGS:
        if has_yaw:
            pose[f"{leg}_hip_yaw"] = 0.0
        pose[f"{leg}_hip_pitch"] = theta
        pose[f"{leg}_knee"] = phi
        pose[f"{leg}_ankle"] = 0.0
        if "leg_spring" in p:
            pose[f"{leg}_extension"] = 0.0

    joints = [dict(name=f"{leg}_ankle", stiffness=p["ankle_spring"]["stiffness"], rest=p["ankle_spring"]["rest"],
                   actuated=False) for leg in LEGS]
    if "leg_spring" in p:
        joints += [dict(name=f"{leg}_extension", stiffness=p["leg_spring"]["stiffness"],
                        rest=p["leg_spring"]["rest"], actuated=False) for leg in LEGS]
    joints += [dict(name=f"{leg}_{joint}", armature=value)
               for leg in LEGS for joint, value in p.get("armature", {}).items()]
    contacts = []
    for leg in LEGS:
        contacts.append(dict(name=f"{leg}_toe", link=f"{leg}_foot", position=(0, 0, -ft["length"]),
                             radius=p["toe_radius"], role="foot"))
    for leg in LEGS:
        contacts.append(dict(name=f"{leg}_knee", link=f"{leg}_shank", position=(0, 0, 0),
                             radius=p["knee_contact_radius"], role="knee"))
    contacts += body_corners("body", "body", (0, 0, 0), p["body"]["size"], p["corner_radius"])
    extras = dict(name=p["name"], urdf=f"{p['name']}.urdf", base="planar" if p["kind"] == "patrush" else "floating",
                  standing_height=standing_height, pose=pose, joints=joints, contacts=contacts, imu="body")
    if p.get("wsm_by_trunk"):
        extras["wsm_width"] = by
    if "stumble_ankle" in p:
        extras["stumble_ankle"] = p["stumble_ankle"]
    info = dict(mass=u.mass, standing_height=standing_height, hip_pitch=theta, knee=phi,
                leg_standing=-z + p["toe_radius"])
    return u.text(), extras, info


def body_corners(prefix, link, centre, size, radius):
    """Four contact spheres at the lower corners of a trunk box, inset by the sphere radius."""
    cx, cy, cz = centre
    sx, sy, sz = size
    out = []
    for tag, fx, fy in (("lf", 1, 1), ("lh", -1, 1), ("rf", 1, -1), ("rh", -1, -1)):
        out.append(dict(name=f"{prefix}_{tag}_corner", link=link,
                        position=(cx + fx * (sx / 2 - radius), cy + fy * (sy / 2 - radius), cz - sz / 2 + radius),
                        radius=radius, role="body"))
    return out


# ---------------------------------------------------------------------------------------------------------------
# Owaki: two trunk segments, roll then yaw spring joint, hip pitch then hip roll per leg on a rigid leg


ROLL_AXIS = "1 0 0"  # positive angle moves the toe left on either side (components/msgs/src/lib.rs)


def build_owaki(p):
    u = Urdf(p["name"], p["title"])
    seg = p["segment"]
    sx, sy, sz = seg["size"]
    ms = seg["mass"]
    u.link("body_front", ms, (0, 0, 0), box_inertia(ms, sx, sy, sz), ((0, 0, 0), box_geom(seg["size"])))
    lim, damp = p["limits"], p["damping"]
    sp = p["spine"]
    # The backbone joint sits at the rear edge of the front segment; roll spring first, then the yaw joint.
    u.joint("spine_roll", "revolute", "body_front", "spine", (-sx / 2, 0, 0), "1 0 0", lim["spine_roll"],
            damp["spine_roll"])
    u.link("spine", sp["mass"], (0, 0, 0), box_inertia(sp["mass"], *sp["size"]), ((0, 0, 0), box_geom(sp["size"])))
    u.joint("spine_yaw", "revolute", "spine", "body_hind", (0, 0, 0), "0 0 1", lim["spine_yaw"], damp["spine_yaw"])
    u.link("body_hind", ms, (-sx / 2, 0, 0), box_inertia(ms, sx, sy, sz), ((-sx / 2, 0, 0), box_geom(seg["size"])))
    hp, lg = p["hip"], p["leg"]
    length = lg["length"]
    for leg in LEGS:
        fore = FORE[leg] > 0
        parent = "body_front" if fore else "body_hind"
        x = p["hip_x_front"] if fore else p["hip_x_hind"]
        u.joint(f"{leg}_hip_pitch", "revolute", parent, f"{leg}_hip", (x, SIDE[leg] * p["hip_y"], p["hip_z"]),
                PITCH_AXIS, lim["hip_pitch"], damp["hip_pitch"])
        u.link(f"{leg}_hip", hp["mass"], (0, 0, hp["com"]), box_inertia(hp["mass"], *hp["size"]),
               ((0, 0, hp["com"]), box_geom(hp["size"])))
        # Both axes through one point: the foot target of App. B then inverts in closed form (components/phase).
        u.joint(f"{leg}_hip_roll", "revolute", f"{leg}_hip", f"{leg}_leg", (0, 0, 0), ROLL_AXIS, lim["hip_roll"],
                damp["hip_roll"])
        u.link(f"{leg}_leg", lg["mass"], (0, 0, -length / 2), cylinder_z_inertia(lg["mass"], lg["radius"], length),
               ((0, 0, -length / 2), cyl_geom(lg["radius"], length)))
    standing_height = -p["hip_z"] + length + p["toe_radius"]
    pose = {}
    for leg in LEGS:
        pose[f"{leg}_hip_pitch"] = 0.0
        pose[f"{leg}_hip_roll"] = 0.0
    joints = [dict(name=n, stiffness=k, rest=r, actuated=False) for n, (k, r) in p["springs"].items()]
    contacts = []
    for leg in LEGS:
        contacts.append(dict(name=f"{leg}_toe", link=f"{leg}_leg", position=(0, 0, -length), radius=p["toe_radius"],
                             role="foot"))
    # No knee contacts: the rigid leg cannot fold, and a fall puts the trunk corners down.
    contacts += body_corners("front", "body_front", (0, 0, 0), seg["size"], p["corner_radius"])
    contacts += body_corners("hind", "body_hind", (-sx / 2, 0, 0), seg["size"], p["corner_radius"])
    extras = dict(name=p["name"], urdf=f"{p['name']}.urdf", base="floating", standing_height=standing_height,
                  pose=pose, joints=joints, contacts=contacts, imu="body_front")
    info = dict(mass=u.mass, standing_height=standing_height, leg_standing=length + p["toe_radius"])
    return u.text(), extras, info


# ---------------------------------------------------------------------------------------------------------------
# TOML writing (the format the Rust parser reads; see the header comment of each file)


def toml_text(e, header):
    out = [f"# {line}" if line else "#" for line in header]
    out.append(f'name = "{e["name"]}"')
    out.append(f'urdf = "{e["urdf"]}"')
    out.append(f'base = "{e["base"]}"')
    out.append(f"standing_height = {f(e['standing_height'])}  # m, root link origin above flat ground, toes touching")
    if "wsm_width" in e:
        out.append(f"wsm_width = {f(e['wsm_width'])}  # m, normalizes the WSM: the trunk's width, as the paper's")
    if "stumble_ankle" in e:
        out.append(f"stumble_ankle = {f(e['stumble_ankle'])}  # rad: the ankle bent toe-back this far reads a stumble")
    out.append("")
    out.append("[standing_pose]")
    for k, v in e["pose"].items():
        out.append(f"{k} = {f(float(v)) if v != 0 else '0.0'}")
    for j in e["joints"]:
        out.append("")
        out.append("[[joint]]")
        out.append(f'name = "{j["name"]}"')
        if "armature" in j:
            out.append(f"armature = {f(j['armature'])}  # kg m^2, reflected rotor inertia")
            continue
        out.append(f"stiffness = {f(j['stiffness'])}")
        out.append(f"rest = {f(j['rest']) if j['rest'] != 0 else '0.0'}")
        out.append(f"actuated = {'true' if j['actuated'] else 'false'}")
    for c in e["contacts"]:
        out.append("")
        out.append("[[contact]]")
        out.append(f'name = "{c["name"]}"')
        out.append(f'link = "{c["link"]}"')
        out.append("position = [" + ", ".join(f(float(x)) if x != 0 else "0.0" for x in c["position"]) + "]")
        out.append(f"radius = {f(c['radius'])}")
        out.append(f'role = "{c["role"]}"')
    out.append("")
    out.append("[imu]")
    out.append(f'link = "{e["imu"]}"')
    out.append("")
    return "\n".join(out)


def build_all():
    files = {}
    infos = {}
    for p in ROBOTS:
        urdf, extras, info = (build_owaki if p["kind"] == "owaki" else build_legged)(p)
        header = [f"Simulation extras for {p['title']}.",
                  "Generated by plant/robots/generate.py; numbers and sources in docs/provenance.md.",
                  "Standing pose: toes straight under the hip pitch axes, ankles at spring rest, computed by forward",
                  "kinematics in generate.py and checked with Pinocchio in tests/python/test_robots.py."]
        files[f"{p['name']}/{p['name']}.urdf"] = urdf
        files[f"{p['name']}/{p['name']}.toml"] = toml_text(extras, header)
        infos[p["name"]] = info
    return files, infos


def main(argv):
    files, infos = build_all()
    check = "--check" in argv
    stale = []
    for rel, text in files.items():
        path = HERE / rel
        if check:
            if not path.exists() or path.read_text() != text:
                stale.append(rel)
        else:
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(text)
    for name, info in infos.items():
        print(name, " ".join(f"{k}={v:.6g}" for k, v in info.items()))
    if stale:
        print("stale (re-run plant/robots/generate.py):", ", ".join(stale), file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
