#!/usr/bin/env python3
"""Replays tagrasp's QD grasps in pybullet with the Franka Panda hand of pybullet_data.

The cross-engine check of the QD episode (BENCHMARKS.md, "Against pybullet"): run by hand, not
by the test command. Needs `pip install pybullet==3.2.7 coacd trimesh numpy` (Python 3.11).

Input: files written by `PROBE_POSES=FILE cargo run --release -p tagrasp-pipeline --example
qd_probe -- OBJECT N` (the object, its mesh file, mass and friction, then one line per genome:
number, tagrasp's outcome, `object_from_hand` as x y z qx qy qz qw). For up to `--per-status`
grasps of each outcome, the script:

- builds the hand from panda.urdf's `panda_hand`, `panda_leftfinger` and `panda_rightfinger`
  (pybullet simulates each collision mesh as its convex hull), the fingers geared together;
- builds the object from a CoACD decomposition of the same mesh (cached in `--cache`), with
  tagrasp's mass (at least 100 g, as tagrasp simulates it) and friction;
- places the open hand at the grasp (the URDF hand frame is tagrasp's hand frame moved
  0.1034 m back along +z: tagrasp's origin is the TCP), records whether the open hand starts
  in collision with the object (penetration deeper than 1 mm), closes the fingers at 0.1 m/s
  with 70 N each in zero gravity with the object damped (0.6 s at most), then turns gravity on
  and runs tagrasp's lift and shake (a 5 cm lift in 0.1 s, 5 mm along each lab axis in 0.1 s
  each, 0.1 rad about each hand axis through the TCP in 0.15 s each, 0.1 s still);
- calls a grasp held when both fingers touch the object at the end.

It prints, per object and tagrasp outcome, the grasps replayed, the fraction pybullet holds and
the fraction that start in collision; then the agreement of Held against Dropped (accuracy and
Cohen's kappa), as a Markdown table.
"""

import argparse
import math
import os
import sys
import tempfile
import xml.etree.ElementTree as ET

import numpy as np
import pybullet as p
import pybullet_data

FLANGE_TO_TCP_M = 0.1034
MAX_FORCE_N = 70.0
FINGER_SPEED_M_PER_S = 0.1
CLOSE_TIME_S = 0.6
CLOSING_DAMPING_PER_S = 20.0
MIN_MASS_KG = 0.1
LIFT_M = 0.05
LIFT_TIME_S = 0.1
SHAKE_TRANSLATION_M = 0.005
SHAKE_TRANSLATION_PERIOD_S = 0.1
SHAKE_ROTATION_RAD = 0.1
SHAKE_ROTATION_PERIOD_S = 0.15
HOLD_TIME_S = 0.1
GRAVITY = (0.0, 0.0, -9.81)
START_COLLISION_M = 0.001


def read_poses(path):
    """The header (dict) and the rows (genome, status, position, quaternion xyzw)."""
    header, rows = {}, []
    with open(path) as f:
        for line in f:
            if line.startswith("#"):
                parts = line[1:].split(maxsplit=1)
                header[parts[0]] = parts[1].strip() if len(parts) > 1 else ""
                continue
            v = line.split()
            if len(v) == 9:
                rows.append((int(v[0]), v[1], [float(x) for x in v[2:5]], [float(x) for x in v[5:9]]))
    return header, rows


def hand_urdf(directory):
    """A URDF of the Panda hand alone, cut out of pybullet_data's panda.urdf."""
    root = ET.parse(os.path.join(pybullet_data.getDataPath(), "franka_panda", "panda.urdf")).getroot()
    keep_links = {"panda_hand", "panda_leftfinger", "panda_rightfinger"}
    keep_joints = {"panda_finger_joint1", "panda_finger_joint2"}
    for child in list(root):
        name = child.get("name")
        if child.tag == "link" and name not in keep_links:
            root.remove(child)
        elif child.tag == "joint" and name not in keep_joints:
            root.remove(child)
    # The hand's inertial frame on its link frame, so that the base pose pybullet reports and
    # the constraint that carries the hand are the URDF hand frame's (the hand is carried
    # along its trajectory; its mass distribution does not matter).
    for link in root.iter("link"):
        if link.get("name") == "panda_hand":
            link.find("inertial").find("origin").set("xyz", "0 0 0")
    meshes = os.path.join(pybullet_data.getDataPath(), "franka_panda")
    for mesh in root.iter("mesh"):
        mesh.set("filename", os.path.join(meshes, mesh.get("filename").replace("package://", "")))
    path = os.path.join(directory, "panda_hand_only.urdf")
    ET.ElementTree(root).write(path)
    return path


def coacd_parts(mesh_path, cache_dir, threshold, iterations):
    """CoACD's convex parts of the mesh (cached as .npz)."""
    os.makedirs(cache_dir, exist_ok=True)
    name = f"{os.path.basename(mesh_path)}.coacd-{threshold}-{iterations}.npz"
    cache = os.path.join(cache_dir, name)
    if os.path.exists(cache):
        data = np.load(cache)
        return [(data[f"v{i}"], data[f"f{i}"]) for i in range(int(data["n"]))]
    import coacd
    import trimesh

    mesh = trimesh.load(mesh_path, force="mesh")
    parts = coacd.run_coacd(
        coacd.Mesh(mesh.vertices, mesh.faces), threshold=threshold, mcts_iterations=iterations
    )
    arrays = {"n": len(parts)}
    for i, (v, f) in enumerate(parts):
        arrays[f"v{i}"], arrays[f"f{i}"] = np.asarray(v), np.asarray(f)
    np.savez(cache, **arrays)
    return [(np.asarray(v), np.asarray(f)) for v, f in parts]


def quat_mul(a, b):
    return p.multiplyTransforms([0, 0, 0], a, [0, 0, 0], b)[1]


def profile(s):
    return math.sin(2 * math.pi * s) - 0.5 * math.sin(4 * math.pi * s)


def tcp_motion(t, up):
    """The TCP's offset (lab) and the hand's rotation about its own axes at `t` s after the
    lift began: tagrasp's `HandMotion`."""
    offset = np.zeros(3)
    rotation = [0.0, 0.0, 0.0, 1.0]
    u = min(t, LIFT_TIME_S)
    offset += up * LIFT_M * 0.5 * (1 - math.cos(math.pi * u / LIFT_TIME_S))
    u = t - LIFT_TIME_S
    for axis in np.eye(3):
        if 0 <= u < SHAKE_TRANSLATION_PERIOD_S:
            offset += axis * SHAKE_TRANSLATION_M * profile(u / SHAKE_TRANSLATION_PERIOD_S)
        u -= SHAKE_TRANSLATION_PERIOD_S
    for axis in np.eye(3):
        if 0 <= u < SHAKE_ROTATION_PERIOD_S:
            angle = SHAKE_ROTATION_RAD * profile(u / SHAKE_ROTATION_PERIOD_S)
            rotation = p.getQuaternionFromAxisAngle(axis.tolist(), angle)
        u -= SHAKE_ROTATION_PERIOD_S
    return offset, rotation


class Replay:
    def __init__(self, header, dt, cache_dir, tmp, threshold, iterations):
        self.dt = dt
        self.client = p.connect(p.DIRECT)
        p.setPhysicsEngineParameter(fixedTimeStep=dt, numSubSteps=0)
        p.setTimeStep(dt)
        self.friction = float(header.get("friction", "1.0"))
        self.mass = max(float(header["mass_kg"]), MIN_MASS_KG)
        self.part_meshes = coacd_parts(header["mesh"], cache_dir, threshold, iterations)
        self.urdf = hand_urdf(tmp)
        self.parts = len(self.part_meshes)

    def object_body(self):
        """The object at the origin, one convex hull per CoACD part (made again after each
        reset, which forgets the shapes)."""
        shapes = [p.createCollisionShape(p.GEOM_MESH, vertices=v.tolist()) for v, _ in self.part_meshes]
        n = len(shapes)
        body = p.createMultiBody(
            baseMass=self.mass / n,
            baseCollisionShapeIndex=shapes[0],
            linkMasses=[self.mass / n] * (n - 1),
            linkCollisionShapeIndices=shapes[1:],
            linkVisualShapeIndices=[-1] * (n - 1),
            linkPositions=[[0, 0, 0]] * (n - 1),
            linkOrientations=[[0, 0, 0, 1]] * (n - 1),
            linkInertialFramePositions=[[0, 0, 0]] * (n - 1),
            linkInertialFrameOrientations=[[0, 0, 0, 1]] * (n - 1),
            linkParentIndices=[0] * (n - 1),
            linkJointTypes=[p.JOINT_FIXED] * (n - 1),
            linkJointAxis=[[0, 0, 0]] * (n - 1),
        )
        for link in range(-1, n - 1):
            p.changeDynamics(body, link, lateralFriction=self.friction)
        return body

    def run(self, position, orientation):
        """(held, started in collision) for the grasp `object_from_hand`."""
        p.resetSimulation()
        p.setPhysicsEngineParameter(fixedTimeStep=self.dt, numSubSteps=0)
        p.setGravity(0, 0, 0)
        obj = self.object_body()
        base_pos, base_orn = p.multiplyTransforms(position, orientation, [0, 0, -FLANGE_TO_TCP_M], [0, 0, 0, 1])
        hand = p.loadURDF(self.urdf, base_pos, base_orn, useFixedBase=False)
        fingers = [0, 1]
        for j in fingers:
            p.resetJointState(hand, j, 0.04)
            p.changeDynamics(hand, j, lateralFriction=self.friction)
        p.changeDynamics(hand, -1, lateralFriction=self.friction)
        started_in_collision = any(
            c[8] < -START_COLLISION_M for c in p.getClosestPoints(hand, obj, 0.0)
        )
        hold = p.createConstraint(hand, -1, -1, -1, p.JOINT_FIXED, [0, 0, 0], [0, 0, 0], base_pos, None, base_orn)
        p.changeConstraint(hold, base_pos, base_orn, maxForce=5000)
        gear = p.createConstraint(hand, 0, hand, 1, p.JOINT_GEAR, [0, 1, 0], [0, 0, 0], [0, 0, 0])
        p.changeConstraint(gear, gearRatio=-1, erp=0.1, maxForce=50)
        damping = 1.0 - math.exp(-CLOSING_DAMPING_PER_S * self.dt)
        p.changeDynamics(obj, -1, linearDamping=0.0, angularDamping=0.0)
        for _ in range(int(round(CLOSE_TIME_S / self.dt))):
            for j in fingers:
                p.setJointMotorControl2(
                    hand, j, p.VELOCITY_CONTROL, targetVelocity=-FINGER_SPEED_M_PER_S, force=MAX_FORCE_N
                )
            v, w = p.getBaseVelocity(obj)
            p.resetBaseVelocity(obj, [x * (1 - damping) for x in v], [x * (1 - damping) for x in w])
            p.stepSimulation()
        p.setGravity(*GRAVITY)
        up = -np.array(GRAVITY) / np.linalg.norm(GRAVITY)
        steps = int(round((LIFT_TIME_S + 3 * (SHAKE_TRANSLATION_PERIOD_S + SHAKE_ROTATION_PERIOD_S) + HOLD_TIME_S) / self.dt))
        for k in range(steps):
            offset, rotation = tcp_motion((k + 1) * self.dt, up)
            tcp_orn = quat_mul(orientation, rotation)
            tcp_pos = (np.array(position) + offset).tolist()
            pos, orn = p.multiplyTransforms(tcp_pos, tcp_orn, [0, 0, -FLANGE_TO_TCP_M], [0, 0, 0, 1])
            p.changeConstraint(hold, pos, orn, maxForce=5000)
            for j in fingers:
                p.setJointMotorControl2(
                    hand, j, p.VELOCITY_CONTROL, targetVelocity=-FINGER_SPEED_M_PER_S, force=MAX_FORCE_N
                )
            p.stepSimulation()
        held = all(len(p.getContactPoints(hand, obj, j)) > 0 for j in fingers)
        return held, started_in_collision


def kappa(pairs):
    """Accuracy and Cohen's kappa of (tagrasp held, pybullet held) pairs."""
    n = len(pairs)
    if n == 0:
        return float("nan"), float("nan")
    agree = sum(a == b for a, b in pairs) / n
    pa = sum(a for a, _ in pairs) / n
    pb = sum(b for _, b in pairs) / n
    expected = pa * pb + (1 - pa) * (1 - pb)
    return agree, (agree - expected) / (1 - expected) if expected < 1 else float("nan")


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("poses", nargs="+", help="files written by qd_probe's PROBE_POSES")
    parser.add_argument("--per-status", type=int, default=150, help="grasps replayed per outcome")
    parser.add_argument("--hz", type=float, default=960.0, help="pybullet steps per second")
    parser.add_argument(
        "--outcomes",
        nargs="*",
        default=[],
        help="qd_probe PROBE_DUMP files (one per poses file, same genomes) whose outcomes replace "
        "the poses files' own, e.g. those of another build",
    )
    parser.add_argument("--threshold", type=float, default=0.02, help="CoACD's concavity threshold")
    parser.add_argument("--iterations", type=int, default=150, help="CoACD's MCTS iterations")
    parser.add_argument("--cache", default=os.path.join(tempfile.gettempdir(), "tagrasp_coacd"))
    args = parser.parse_args()
    groups = [
        ("Held", {"Held"}),
        ("Dropped", {"Dropped"}),
        ("Unsettled", {"Unsettled"}),
        ("Miss/NoContact", {"Miss", "NoContact"}),
    ]
    print(f"pybullet {p.getAPIVersion()}, step 1/{args.hz:.0f} s")
    print("| object | tagrasp outcome | grasps | held in pybullet | start in collision |")
    print("|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        for index, path in enumerate(args.poses):
            header, rows = read_poses(path)
            if index < len(args.outcomes):
                with open(args.outcomes[index]) as f:
                    outcome = dict(line.split()[:2] for line in f if line.strip())
                rows = [(g, outcome[str(g)], pos, orn) for g, _, pos, orn in rows]
            replay = Replay(header, 1.0 / args.hz, args.cache, tmp, args.threshold, args.iterations)
            pairs = []
            for label, statuses in groups:
                chosen = [r for r in rows if r[1] in statuses][: args.per_status]
                held = collided = 0
                for _, status, position, orientation in chosen:
                    h, c = replay.run(position, orientation)
                    held += h
                    collided += c
                    if status in ("Held", "Dropped"):
                        pairs.append((status == "Held", h))
                n = max(len(chosen), 1)
                print(
                    f"| {header['object']} | {label} | {len(chosen)} | {held / n:.2f} | {collided / n:.2f} |"
                )
            accuracy, k = kappa(pairs)
            print(
                f"| {header['object']} | Held vs Dropped agreement | {len(pairs)} | {accuracy:.2f} "
                f"(kappa {k:.2f}) | {replay.parts} CoACD parts |"
            )
            p.disconnect(replay.client)
    return 0


if __name__ == "__main__":
    sys.exit(main())
