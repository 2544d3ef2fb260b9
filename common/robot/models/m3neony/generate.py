#!/usr/bin/env python3
"""Writes robot.urdf and skin.csv (beside this script) for the VStone M3-Neony small humanoid.

The model is a box-per-link approximation of the robot of the TbT papers: 22 servos, 90 tactile
sensors, an IMU in the chest, about 0.52 m tall and 2.8 kg. Geometry is kept in one place (the
tables below) so that the skin patches are derived from the very boxes the URDF declares, and a
change of a box moves its sensors with it.

Run: python3 generate.py   (stdlib only; the outputs are committed, re-run after editing)
"""
import math
import os

HERE = os.path.dirname(os.path.abspath(__file__))

# Efforts (N m) and speeds (rad/s) per body part, from the class of servo each part carries.
LEG = (2.5, 5.2)
WAIST = (2.0, 5.2)
ARM = (1.2, 6.0)
NECK = (0.6, 6.0)
DAMPING = 0.02   # N m s / rad, servo gear train
FRICTION = 0.01  # N m

# ---------------------------------------------------------------------------------------------
# Links: name -> (mass kg, box size (x, y, z) m, box centre in the link frame, colour).
# The box is the <collision> and the <visual>; the centre of mass is the box centre.
LINKS = {}

# Thigh against calf. The leg boxes meet at the knee housing (their corners cross from ~80 deg of
# knee bend), so thigh and shin do not collide with each other; what touches in a deep squat is a
# pad on each: its face lies on a plane through the knee axis, PAD_TILT off the leg's back, so the
# two faces close like a book and meet flat at a knee angle of 180 deg - 2 PAD_TILT (126 deg, 2.2
# rad; the limit is 2.4). They start PAD_FROM along the face from the axis: nearer, the other
# leg box's back edge would reach the pad before the other pad does.
PAD_TILT = math.radians(27.0)
PAD_FROM, PAD_TO = 0.056, 0.072   # m along the face, from the knee axis
PAD_MID = (PAD_FROM + PAD_TO) / 2
PAD_SIZE = (0.014, 0.04, PAD_TO - PAD_FROM)  # thickness (into the leg), width, length
PAD_MASS = 0.001  # kg; heavier pads: see the model README


def link(name, mass, size, centre, colour="grey"):
    LINKS[name] = (mass, size, centre, colour)


link("pelvis", 0.30, (0.07, 0.11, 0.04), (0.0, 0.0, 0.0), "dark")
link("waist_link", 0.06, (0.04, 0.05, 0.02), (0.0, 0.0, 0.01))
link("torso", 0.55, (0.08, 0.13, 0.10), (0.0, 0.0, 0.06), "white")
link("neck_link", 0.04, (0.03, 0.03, 0.02), (0.0, 0.0, 0.01))
link("head", 0.18, (0.07, 0.08, 0.065), (0.005, 0.0, 0.04), "white")
for side, s in (("l", 1.0), ("r", -1.0)):
    # Arms hang along -z from the shoulder; the hand is a rigid extension of the forearm.
    link(f"{side}_shoulder_link", 0.05, (0.03, 0.03, 0.03), (0.0, s * 0.015, 0.0))
    link(f"{side}_upper_arm", 0.11, (0.035, 0.035, 0.085), (0.0, 0.0, -0.0425), "white")
    link(f"{side}_forearm", 0.09, (0.03, 0.03, 0.08), (0.0, 0.0, -0.04), "white")
    link(f"{side}_hand", 0.03, (0.035, 0.02, 0.045), (0.0, 0.0, -0.0225), "dark")
    # Legs: the yaw housing sits high enough that a pitching thigh cannot reach it.
    link(f"{side}_hip_yaw_link", 0.04, (0.04, 0.04, 0.015), (0.0, 0.0, -0.0075))
    link(f"{side}_hip_roll_link", 0.06, (0.035, 0.04, 0.03), (0.0, 0.0, 0.0))
    link(f"{side}_thigh", 0.17 - PAD_MASS, (0.045, 0.05, 0.085), (0.0, 0.0, -0.0475), "white")
    link(f"{side}_shin", 0.14 - PAD_MASS, (0.045, 0.05, 0.078), (0.0, 0.0, -0.044), "white")
    # Hamstring and calf: the pads that meet behind the knee in a deep squat (PAD_* below).
    link(f"{side}_thigh_pad", PAD_MASS, PAD_SIZE, (PAD_SIZE[0] / 2, 0.0, PAD_MID), "white")
    link(f"{side}_calf_pad", PAD_MASS, PAD_SIZE, (PAD_SIZE[0] / 2, 0.0, -PAD_MID), "white")
    link(f"{side}_ankle_link", 0.05, (0.03, 0.035, 0.02), (0.0, 0.0, 0.0))
    link(f"{side}_foot", 0.11, (0.10, 0.06, 0.02), (0.01, 0.0, -0.02), "dark")

# ---------------------------------------------------------------------------------------------
# Joints, in file order (= motor order for the actuated ones):
# (name, type, parent, child, origin xyz, axis, lower, upper, (effort, velocity), sign comment).
# Axes are NOT mirrored between left and right: a positive angle turns both sides the same way
# about the same body axis, so left/right ranges are mirror images of each other.
JOINTS = []


def joint(name, parent, child, xyz, axis=None, lower=0.0, upper=0.0, part=None, sign="",
          rpy=(0.0, 0.0, 0.0)):
    kind = "fixed" if axis is None else "revolute"
    JOINTS.append((name, kind, parent, child, xyz, axis, lower, upper, part, sign, rpy))


Y, X, Z, NEG_Y = (0, 1, 0), (1, 0, 0), (0, 0, 1), (0, -1, 0)
joint("m00.neckY", "torso", "neck_link", (0, 0, 0.11), Z, -1.5, 1.5, NECK, "+ turns the head left")
joint("m01.neckP", "neck_link", "head", (0, 0, 0.02), Y, -0.6, 0.6, NECK, "+ nods down")
joint("m02.waistY", "pelvis", "waist_link", (0, 0, 0.02), Z, -1.5, 1.5, WAIST,
      "+ turns the chest left")
joint("m03.waistP", "waist_link", "torso", (0, 0, 0.02), Y, -0.5, 0.8, WAIST,
      "+ leans the chest forward")
for side, s in (("l", 1.0), ("r", -1.0)):
    yaw = (-0.4, 0.8) if s > 0 else (-0.8, 0.4)    # + turns the toes left (out for l, in for r)
    roll = (-0.25, 0.8) if s > 0 else (-0.8, 0.25)  # + swings the leg left (out for l, in for r)
    joint(f"m{4 + (0 if s > 0 else 6):02d}.{side}HipY", "pelvis", f"{side}_hip_yaw_link",
          (0, s * 0.04, -0.02), Z, *yaw, LEG, "+ turns the toes left")
    joint(f"m{5 + (0 if s > 0 else 6):02d}.{side}HipR", f"{side}_hip_yaw_link",
          f"{side}_hip_roll_link", (0, 0, -0.04), X, *roll, LEG, "+ swings the leg to the left")
    joint(f"m{6 + (0 if s > 0 else 6):02d}.{side}HipP", f"{side}_hip_roll_link", f"{side}_thigh",
          (0, 0, 0), Y, -1.7, 0.6, LEG, "+ swings the leg backward, - lifts it forward")
    joint(f"m{7 + (0 if s > 0 else 6):02d}.{side}Knee", f"{side}_thigh", f"{side}_shin",
          (0, 0, -0.095), Y, 0.0, 2.4, LEG, "+ bends the knee (shin swings backward)")
    joint(f"m{8 + (0 if s > 0 else 6):02d}.{side}AnkP", f"{side}_shin", f"{side}_ankle_link",
          (0, 0, -0.095), Y, -1.0, 1.0, LEG, "+ points the toes down")
    joint(f"m{9 + (0 if s > 0 else 6):02d}.{side}AnkR", f"{side}_ankle_link", f"{side}_foot",
          (0, 0, 0), X, -0.5, 0.5, LEG, "+ raises the left edge of the sole")
for side, s in (("l", 1.0), ("r", -1.0)):
    base = 16 if s > 0 else 19
    roll = (-0.2, 2.8) if s > 0 else (-2.8, 0.2)   # + swings the arm left (out for l, in for r)
    joint(f"m{base:02d}.{side}ShP", "torso", f"{side}_shoulder_link", (0, s * 0.07, 0.085), Y,
          -3.1, 1.0, ARM, "+ swings the arm backward, - raises it forward")
    joint(f"m{base + 1:02d}.{side}ShR", f"{side}_shoulder_link", f"{side}_upper_arm",
          (0, s * 0.03, 0), X, *roll, ARM, "+ swings the arm to the left")
    joint(f"m{base + 2:02d}.{side}Elbow", f"{side}_upper_arm", f"{side}_forearm",
          (0, 0, -0.085), NEG_Y, 0.0, 2.3, ARM, "+ bends the elbow (forearm swings forward)")
joint("l_hand_joint", "l_forearm", "l_hand", (0, 0, -0.08))
joint("r_hand_joint", "r_forearm", "r_hand", (0, 0, -0.08))
joint("imu_joint", "torso", "imu_link", (0, 0, 0.05))
for side in ("l", "r"):
    # Pad frames: origin on the knee axis, -x the pad's outward face normal, +-z along the face.
    joint(f"{side}_thigh_pad_joint", f"{side}_thigh", f"{side}_thigh_pad", (0, 0, -0.095),
          rpy=(0.0, -PAD_TILT, 0.0))
    joint(f"{side}_calf_pad_joint", f"{side}_shin", f"{side}_calf_pad", (0, 0, 0),
          rpy=(0.0, PAD_TILT, 0.0))

MOTOR_ORDER = ["m00.neckY", "m01.neckP", "m02.waistY", "m03.waistP", "m04.lHipY", "m05.lHipR",
               "m06.lHipP", "m07.lKnee", "m08.lAnkP", "m09.lAnkR", "m10.rHipY", "m11.rHipR",
               "m12.rHipP", "m13.rKnee", "m14.rAnkP", "m15.rAnkR", "m16.lShP", "m17.lShR",
               "m18.lElbow", "m19.rShP", "m20.rShR", "m21.rElbow"]
assert [j[0] for j in JOINTS if j[1] != "fixed"] == MOTOR_ORDER

# ---------------------------------------------------------------------------------------------
# Skin: (camelName, link, face, {axis: coordinate} of the patch centre in the face plane (the box
# centre where not given), (su, sv) m, full scale N). Faces are named by their outward normal in
# the link frame. u/v per face: side faces have v = +z and u horizontal, so that v = n x u;
# top: u = +x, v = +y; bottom: u = +x, v = -y.
FACES = {
    "+x": ((1, 0, 0), (0, 1, 0)), "-x": ((-1, 0, 0), (0, -1, 0)),
    "+y": ((0, 1, 0), (-1, 0, 0)), "-y": ((0, -1, 0), (1, 0, 0)),
    "+z": ((0, 0, 1), (1, 0, 0)), "-z": ((0, 0, -1), (1, 0, 0)),
}
SKIN_N = 10.0   # N, a firm finger press
SOLE_N = 20.0   # N, a standing robot puts ~1.7-3.5 N on each sole patch
NOISE = 0.005   # fraction of full scale
SENSORS = []


def sensor(name, link_name, face, at, size, full_scale=SKIN_N):
    SENSORS.append((name, link_name, face, at, size, full_scale))


for side, s in (("l", 1.0), ("r", -1.0)):
    out, inn = ("+y", "-y") if s > 0 else ("-y", "+y")
    thigh, shin, foot = f"{side}_thigh", f"{side}_shin", f"{side}_foot"
    sensor(f"{side}HipB", thigh, "-x", {"z": -0.025}, (0.04, 0.035))
    sensor(f"{side}HipF", thigh, "+x", {"z": -0.025}, (0.04, 0.035))
    sensor(f"{side}ThighF", thigh, "+x", {"z": -0.068}, (0.04, 0.035))
    sensor(f"{side}ThighB", f"{side}_thigh_pad", "-x", {}, (0.035, 0.014))
    sensor(f"{side}ThighOut", thigh, out, {}, (0.035, 0.07))
    sensor(f"{side}ThighIn", thigh, inn, {}, (0.035, 0.07))
    sensor(f"{side}ShinF", shin, "+x", {}, (0.04, 0.065))
    sensor(f"{side}Calf", f"{side}_calf_pad", "-x", {}, (0.035, 0.014))
    sensor(f"{side}ShinOut", shin, out, {}, (0.035, 0.065))
    sensor(f"{side}ShinIn", shin, inn, {}, (0.035, 0.065))
    # The sole is tiled edge to edge, 4 along x by 2 across, so that every point of it (the box
    # corners where a physics engine puts its contact points included) is under some sensor.
    for row, x in (("Toe", 0.0475), ("Ball", 0.0225), ("Arch", -0.0025), ("Heel", -0.0275)):
        sensor(f"{side}{row}In", foot, "-z", {"x": x, "y": -s * 0.015}, (0.025, 0.03), SOLE_N)
        sensor(f"{side}{row}Out", foot, "-z", {"x": x, "y": s * 0.015}, (0.025, 0.03), SOLE_N)
for prefix, y in (("l", 0.04), ("", 0.0), ("r", -0.04)):
    sensor(prefix + ("Chest" if prefix else "chest"), "torso", "+x", {"y": y, "z": 0.085},
           (0.035, 0.04))
for prefix, y in (("l", 0.04), ("", 0.0), ("r", -0.04)):
    sensor(prefix + ("Belly" if prefix else "belly"), "torso", "+x", {"y": y, "z": 0.035},
           (0.035, 0.04))
for prefix, y in (("l", 0.04), ("", 0.0), ("r", -0.04)):
    sensor(prefix + ("UpBack" if prefix else "upBack"), "torso", "-x", {"y": y, "z": 0.085},
           (0.035, 0.04))
for prefix, y in (("l", 0.04), ("", 0.0), ("r", -0.04)):
    sensor(prefix + ("LowBack" if prefix else "lowBack"), "torso", "-x", {"y": y, "z": 0.035},
           (0.035, 0.04))
sensor("lSideUp", "torso", "+y", {"z": 0.085}, (0.06, 0.04))
sensor("lSideLow", "torso", "+y", {"z": 0.035}, (0.06, 0.04))
sensor("rSideUp", "torso", "-y", {"z": 0.085}, (0.06, 0.04))
sensor("rSideLow", "torso", "-y", {"z": 0.035}, (0.06, 0.04))
sensor("lShoulder", "torso", "+z", {"y": 0.045}, (0.05, 0.03))
sensor("rShoulder", "torso", "+z", {"y": -0.045}, (0.05, 0.03))
sensor("lPelvisF", "pelvis", "+x", {"y": 0.027}, (0.045, 0.03))
sensor("rPelvisF", "pelvis", "+x", {"y": -0.027}, (0.045, 0.03))
sensor("lButt", "pelvis", "-x", {"y": 0.027}, (0.045, 0.03))
sensor("rButt", "pelvis", "-x", {"y": -0.027}, (0.045, 0.03))
sensor("lPelvisSide", "pelvis", "+y", {}, (0.06, 0.03))
sensor("rPelvisSide", "pelvis", "-y", {}, (0.06, 0.03))
for side, s in (("l", 1.0), ("r", -1.0)):
    out, inn = ("+y", "-y") if s > 0 else ("-y", "+y")
    upper, fore, hand = f"{side}_upper_arm", f"{side}_forearm", f"{side}_hand"
    sensor(f"{side}UpArmF", upper, "+x", {}, (0.03, 0.07))
    sensor(f"{side}UpArmB", upper, "-x", {}, (0.03, 0.07))
    sensor(f"{side}UpArmOut", upper, out, {}, (0.03, 0.07))
    sensor(f"{side}UpArmIn", upper, inn, {}, (0.03, 0.07))
    sensor(f"{side}ForearmF", fore, "+x", {}, (0.025, 0.065))
    sensor(f"{side}ForearmB", fore, "-x", {}, (0.025, 0.065))
    sensor(f"{side}ForearmOut", fore, out, {}, (0.025, 0.065))
    sensor(f"{side}ForearmIn", fore, inn, {}, (0.025, 0.065))
    sensor(f"{side}Palm", hand, inn, {}, (0.03, 0.04))
    sensor(f"{side}HandTip", hand, "-z", {}, (0.03, 0.015))
sensor("headTopF", "head", "+z", {"x": 0.02}, (0.03, 0.06))
sensor("headTopB", "head", "+z", {"x": -0.012}, (0.03, 0.06))
sensor("forehead", "head", "+x", {"z": 0.055}, (0.06, 0.025))
sensor("chin", "head", "-z", {"x": 0.025}, (0.02, 0.04))
sensor("lCheek", "head", "+y", {"x": 0.02, "z": 0.025}, (0.025, 0.025))
sensor("rCheek", "head", "-y", {"x": 0.02, "z": 0.025}, (0.025, 0.025))
sensor("lTemple", "head", "+y", {"x": 0.0, "z": 0.055}, (0.03, 0.02))
sensor("rTemple", "head", "-y", {"x": 0.0, "z": 0.055}, (0.03, 0.02))
sensor("backHead", "head", "-x", {"z": 0.052}, (0.06, 0.03))
sensor("nape", "head", "-x", {"z": 0.02}, (0.05, 0.02))

assert len(SENSORS) == 90, len(SENSORS)
assert SENSORS[0][0] == "lHipB" and SENSORS[1][0] == "lHipF"


# ---------------------------------------------------------------------------------------------
def cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def patch(link_name, face, at, size):
    """Centre, normal, u of a patch on `face` of the link's box; asserts that it fits."""
    _, box, centre, _ = LINKS[link_name]
    normal, u = FACES[face]
    v = cross(normal, u)
    axis = "xyz".index(face[1])
    c = list(centre)
    c[axis] += normal[axis] * box[axis] / 2
    for name, value in at.items():
        k = "xyz".index(name)
        assert k != axis, (link_name, face, at)
        c[k] = value
    for k in range(3):
        if k == axis:
            continue
        half = abs(u[k]) * size[0] / 2 + abs(v[k]) * size[1] / 2
        assert abs(c[k] - centre[k]) + half <= box[k] / 2 + 1e-9, (link_name, face, at, size)
    return tuple(round(x, 6) for x in c), normal, u


def fmt(x):
    text = f"{x:.6f}".rstrip("0").rstrip(".")
    return "0" if text in ("-0", "") else text


def vec(v):
    return " ".join(fmt(x) for x in v)


def box_inertia(mass, size):
    x, y, z = size
    return (mass * (y * y + z * z) / 12, mass * (x * x + z * z) / 12, mass * (x * x + y * y) / 12)


def world_frames():
    """Link origins in the world with every joint at 0 and the pelvis at the origin (only pads
    are rotated, and they are far from the floor: rotations are left out)."""
    frames = {"pelvis": (0.0, 0.0, 0.0)}
    pending = list(JOINTS)
    while pending:
        for j in list(pending):
            if j[2] in frames:
                p = frames[j[2]]
                frames[j[3]] = tuple(p[k] + j[4][k] for k in range(3))
                pending.remove(j)
    return frames


def standing_height():
    frames = world_frames()
    unrotated = {j[3] for j in JOINTS if j[10] == (0.0, 0.0, 0.0)} | {"pelvis"}
    lowest = min(frames[n][2] + c[2] - b[2] / 2 for n, (_, b, c, _) in LINKS.items()
                 if n in unrotated)
    return -lowest


COLOURS = {"grey": "0.45 0.45 0.5 1", "white": "0.92 0.92 0.9 1", "dark": "0.2 0.2 0.25 1"}


def write_urdf(path):
    height = standing_height()
    total = sum(m for m, _, _, _ in LINKS.values())
    out = []
    w = out.append
    w('<?xml version="1.0"?>')
    w("<!-- GENERATED by generate.py: edit that script and re-run it, not this file. -->")
    w("<!--")
    w("  VStone M3-Neony (the robot of the Teaching-by-Touching papers), one box per link;")
    w("  the thigh and calf pads meet behind the knee in a deep squat (generate.py, PAD_*).")
    w(f"  {len(MOTOR_ORDER)} servos (joints m00..m21 below, in motor order), "
      f"{len(SENSORS)} skin patches (skin.csv), an IMU (imu_link).")
    w(f"  Total mass {total:.3f} kg. Frames: x forward, y left, z up (REP 103).")
    w(f"  standing_height = {height:.4f} m: with every joint at 0 and the pelvis origin at this")
    w("  height (pelvis axes aligned with the world), the soles (lowest box faces) are at z = 0.")
    w("  Joint axes are not mirrored left/right: each joint's comment says what + does.")
    w("  Inertias: solid boxes, I = m/12 (b^2 + c^2) about the box centre.")
    w("-->")
    w('<robot name="m3neony">')
    for colour, rgba in COLOURS.items():
        w(f'  <material name="{colour}"><color rgba="{rgba}"/></material>')
    for name, (mass, size, centre, colour) in LINKS.items():
        ixx, iyy, izz = box_inertia(mass, size)
        w(f'  <link name="{name}">')
        w("    <inertial>")
        w(f'      <origin xyz="{vec(centre)}" rpy="0 0 0"/>')
        w(f'      <mass value="{fmt(mass)}"/>')
        w(f'      <inertia ixx="{ixx:.6e}" ixy="0" ixz="0" iyy="{iyy:.6e}" iyz="0" '
          f'izz="{izz:.6e}"/>')
        w("    </inertial>")
        w("    <visual>")
        w(f'      <origin xyz="{vec(centre)}" rpy="0 0 0"/>')
        w(f'      <geometry><box size="{vec(size)}"/></geometry>')
        w(f'      <material name="{colour}"/>')
        w("    </visual>")
        w("    <collision>")
        w(f'      <origin xyz="{vec(centre)}" rpy="0 0 0"/>')
        w(f'      <geometry><box size="{vec(size)}"/></geometry>')
        w("    </collision>")
        w("  </link>")
    w("  <!-- The IMU frame: massless, no geometry, fixed to the chest. -->")
    w('  <link name="imu_link"/>')
    for name, kind, parent, child, xyz, axis, lower, upper, part, sign, rpy in JOINTS:
        if sign:
            w(f"  <!-- {name}: {sign} -->")
        w(f'  <joint name="{name}" type="{kind}">')
        w(f'    <parent link="{parent}"/>')
        w(f'    <child link="{child}"/>')
        w(f'    <origin xyz="{vec(xyz)}" rpy="{vec(rpy)}"/>')
        if kind != "fixed":
            w(f'    <axis xyz="{vec(axis)}"/>')
            w(f'    <limit lower="{fmt(lower)}" upper="{fmt(upper)}" effort="{fmt(part[0])}" '
              f'velocity="{fmt(part[1])}"/>')
            w(f'    <dynamics damping="{fmt(DAMPING)}" friction="{fmt(FRICTION)}"/>')
        w("  </joint>")
    w("</robot>")
    with open(path, "w", encoding="utf-8") as f:
        f.write("\n".join(out) + "\n")
    return height, total


def write_skin(path):
    out = ["# GENERATED by generate.py: edit that script and re-run it, not this file.",
           "# TbT skin map of the M3-Neony (format: ../../README.md). Link frame, metres, N.",
           "format,tbt-skin,1",
           "id,name,link,cx,cy,cz,nx,ny,nz,ux,uy,uz,su,sv,full_scale,noise"]
    for i, (name, link_name, face, at, size, full_scale) in enumerate(SENSORS):
        c, n, u = patch(link_name, face, at, size)
        row = [str(i), f"s{i:02d}.{name}", link_name, *map(fmt, c), *map(fmt, n), *map(fmt, u),
               fmt(size[0]), fmt(size[1]), fmt(full_scale), fmt(NOISE)]
        out.append(",".join(row))
    with open(path, "w", encoding="utf-8") as f:
        f.write("\n".join(out) + "\n")


if __name__ == "__main__":
    height, total = write_urdf(os.path.join(HERE, "robot.urdf"))
    write_skin(os.path.join(HERE, "skin.csv"))
    weight_per_sole_patch = total * 9.81 / sum(1 for s in SENSORS if s[5] == SOLE_N)
    print(f"robot.urdf: {len(LINKS) + 1} links, {len(JOINTS)} joints, {total:.3f} kg, "
          f"standing height {height:.4f} m")
    print(f"skin.csv: {len(SENSORS)} sensors; standing, each sole patch carries "
          f"{weight_per_sole_patch:.2f} N = {weight_per_sole_patch / SOLE_N:.3f} of full scale")
    assert math.isclose(height, 0.28, abs_tol=1e-9), height
