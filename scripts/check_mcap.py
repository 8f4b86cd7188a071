#!/usr/bin/env python3
"""Checks a tagrasp MCAP file against the run folder it was made from, with the `mcap` package
(PyPI), a reader tagrasp did not write.

    python3 scripts/check_mcap.py RUN.mcap RUN_DIR

Checks the schemas (Foxglove names, jsonschema encoding, JSON text titled by the name), the
channels (json encoding, the schema each topic should have), the message counts (one per static
topic, one per plan waypoint on /tf and /plan/arm, as in the summary's statistics), the point
cloud against segmentation.ply (count, coordinates, labels) and vocabulary.json, every ranked
pose and g* against grasps.json, and the plan's transforms against plan.json (increasing log
times, the object in panda_link0, the TCP through the link chain at the grasp and the lift).
Prints one line per problem and exits 1, or "check_mcap: OK ..." and exits 0; exits 2 when the
`mcap` package is missing (`pip install --user mcap`).
"""

import base64
import json
import math
import os
import struct
import sys
from pathlib import Path

try:
    from mcap.reader import make_reader
except ImportError:
    print(
        "check_mcap: the Python 'mcap' package is missing: pip install --user mcap",
        file=sys.stderr,
    )
    sys.exit(2)

SCHEMA_OF = {
    "/object/points": "foxglove.PointCloud",
    "/object/mesh": "foxglove.SceneUpdate",
    "/object/parts": "foxglove.SceneUpdate",
    "/grasps": "foxglove.PosesInFrame",
    "/grasps/best": "foxglove.SceneUpdate",
    "/tf": "foxglove.FrameTransforms",
    "/plan/arm": "foxglove.SceneUpdate",
    "/plan/targets": "foxglove.PosesInFrame",
}

problems = []


def problem(text):
    problems.append(text)


def close(a, b, tol):
    return all(abs(x - y) <= tol for x, y in zip(a, b)) and len(a) == len(b)


def read_ply(path):
    """Points and labels of a tagrasp segmentation.ply (binary little endian or ascii)."""
    with open(path, "rb") as f:
        data = f.read()
    end = data.index(b"end_header\n") + len(b"end_header\n")
    header = data[:end].decode("ascii").splitlines()
    count = next(int(l.split()[2]) for l in header if l.startswith("element vertex"))
    points, labels = [], []
    if "format ascii 1.0" in header:
        for line in data[end:].decode("ascii").split("\n")[:count]:
            v = line.split()
            points.append(tuple(float(x) for x in v[:3]))
            labels.append(int(v[9]))
    else:
        record = struct.Struct("<6f3Bi")
        for i in range(count):
            v = record.unpack_from(data, end + i * record.size)
            points.append(v[:3])
            labels.append(v[9])
    return points, labels


def q_mul(a, b):
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    )


def q_rot(q, v):
    x, y, z, w = q_mul(q_mul(q, (v[0], v[1], v[2], 0.0)), (-q[0], -q[1], -q[2], q[3]))
    return (x, y, z)


def compose(a, b):
    """(translation, quaternion) a * b."""
    t = q_rot(a[1], b[0])
    return ((a[0][0] + t[0], a[0][1] + t[1], a[0][2] + t[2]), q_mul(a[1], b[1]))


def xyz(v):
    return (v["x"], v["y"], v["z"])


def xyzw(v):
    return (v["x"], v["y"], v["z"], v["w"])


def same_rotation(a, b, tol):
    dot = abs(sum(x * y for x, y in zip(a, b)))
    return dot >= 1.0 - tol


def main():
    if len(sys.argv) != 3:
        print(__doc__, file=sys.stderr)
        return 2
    mcap_path, run_dir = sys.argv[1], sys.argv[2]
    with open(mcap_path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        if summary is None:
            print(f"check_mcap: {mcap_path}: no summary section", file=sys.stderr)
            return 1
        messages = {}
        log_times = {}
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            messages.setdefault(channel.topic, []).append(json.loads(message.data))
            log_times.setdefault(channel.topic, []).append(message.log_time)

    # Schemas and channels.
    for schema in summary.schemas.values():
        if schema.encoding != "jsonschema":
            problem(f"schema {schema.name}: encoding {schema.encoding!r}, expected jsonschema")
        try:
            text = json.loads(schema.data)
            if text.get("title") != schema.name:
                problem(f"schema {schema.name}: titled {text.get('title')!r}")
        except ValueError as e:
            problem(f"schema {schema.name}: not JSON: {e}")
    topics = {}
    for channel in summary.channels.values():
        topics[channel.topic] = channel
        name = summary.schemas[channel.schema_id].name
        if channel.message_encoding != "json":
            problem(f"{channel.topic}: message encoding {channel.message_encoding!r}")
        if SCHEMA_OF.get(channel.topic) != name:
            problem(f"{channel.topic}: schema {name}, expected {SCHEMA_OF.get(channel.topic)}")

    grasps_path = os.path.join(run_dir, "grasps.json")
    plan_path = os.path.join(run_dir, "plan.json")
    grasps = json.load(open(grasps_path)) if os.path.exists(grasps_path) else None
    plan = json.load(open(plan_path)) if os.path.exists(plan_path) else None
    expected = {"/object/points": 1, "/object/parts": 1}
    if "/object/mesh" in topics:
        expected["/object/mesh"] = 1
    if grasps is not None:
        expected["/grasps"] = 1
        if grasps["best"] is not None:
            expected["/grasps/best"] = 1
    if plan is not None:
        n = len(plan["waypoints"])
        expected.update({"/tf": n, "/plan/arm": n, "/plan/targets": 1})
    if sorted(topics) != sorted(expected):
        problem(f"topics {sorted(topics)}, expected {sorted(expected)}")
    counts = summary.statistics.channel_message_counts if summary.statistics else {}
    for topic, n in expected.items():
        got = len(messages.get(topic, []))
        stat = counts.get(topics[topic].id) if topic in topics else None
        if got != n or stat != n:
            problem(f"{topic}: {got} messages ({stat} in the statistics), expected {n}")

    # The point cloud against segmentation.ply and vocabulary.json.
    points, labels = read_ply(os.path.join(run_dir, "segmentation.ply"))
    vocabulary = json.load(open(os.path.join(run_dir, "vocabulary.json")))
    cloud = messages.get("/object/points", [None])[0]
    n_points = 0
    if cloud is not None:
        fields = {f["name"]: (f["offset"], f["type"]) for f in cloud["fields"]}
        if cloud["frame_id"] != "object":
            problem(f"/object/points: frame {cloud['frame_id']!r}")
        for name, want in [("x", (0, 7)), ("y", (4, 7)), ("z", (8, 7)), ("label", (16, 5))]:
            if fields.get(name) != want:
                problem(f"/object/points: field {name} is {fields.get(name)}, expected {want}")
        for name in ["red", "green", "blue", "alpha"]:
            if fields.get(name, (0, 0))[1] != 1:
                problem(f"/object/points: field {name} is not uint8")
        data = base64.b64decode(cloud["data"])
        stride = cloud["point_stride"]
        n_points = len(data) // stride
        if n_points * stride != len(data) or n_points != len(points):
            problem(f"/object/points: {len(data)} bytes of stride {stride} for {len(points)} points")
        else:
            hist = [0] * len(vocabulary["labels"])
            for i in range(n_points):
                x, y, z = struct.unpack_from("<3f", data, i * stride)
                (label,) = struct.unpack_from("<I", data, i * stride + 16)
                if (x, y, z) != tuple(points[i]) or label != labels[i]:
                    problem(f"/object/points: point {i} is {(x, y, z, label)}, the PLY has "
                            f"{tuple(points[i]) + (labels[i],)}")
                    break
                if label < len(hist):
                    hist[label] += 1
            if hist != vocabulary["points_per_label"]:
                problem(f"/object/points: points per label {hist}, vocabulary.json has "
                        f"{vocabulary['points_per_label']}")
    parts = messages.get("/object/parts", [None])[0]
    if parts is not None:
        names = {m["value"] for e in parts["entities"] for m in e["metadata"] if m["key"] == "label"}
        used = {l for l, c in zip(vocabulary["labels"], vocabulary["points_per_label"]) if c > 0}
        if names != used:
            problem(f"/object/parts: parts {sorted(names)}, vocabulary.json has {sorted(used)}")

    # The ranked grasps and g* against grasps.json.
    if grasps is not None and "/grasps" in messages:
        poses = messages["/grasps"][0]["poses"]
        ranking = grasps["ranking"]
        if len(poses) != len(ranking):
            problem(f"/grasps: {len(poses)} poses, grasps.json ranks {len(ranking)}")
        for pose, entry in zip(poses, ranking):
            if not close(xyz(pose["position"]), entry["pose"]["position"], 1e-6) or not close(
                xyzw(pose["orientation"]), entry["pose"]["orientation"], 1e-6
            ):
                problem(f"/grasps: rank {entry['rank']} pose {pose} differs from grasps.json")
                break
        if grasps["best"] is not None and "/grasps/best" in messages:
            best = next(e for e in ranking if e["archive_index"] == grasps["best"])
            entity = messages["/grasps/best"][0]["entities"][0]
            meta = {m["key"]: m["value"] for m in entity["metadata"]}
            if entity["id"] != "g*" or meta.get("archive_index") != str(best["archive_index"]):
                problem(f"/grasps/best: {entity['id']} {meta}, g* is archive #{best['archive_index']}")
            pose = poses[best["rank"]]
            # The Franka meshes: housing and two fingers, each as many vertices as its OBJ file.
            meshes = Path(__file__).resolve().parent.parent / "assets" / "panda_hand"
            def obj_vertices(name):
                return sum(1 for line in open(meshes / name) if line.startswith("v "))
            expected_vertices = [obj_vertices("hand.obj")] + [obj_vertices("finger.obj")] * 2
            lists = entity["triangles"]
            if [len(t["points"]) for t in lists] != expected_vertices:
                problem(f"/grasps/best: triangle lists of {[len(t['points']) for t in lists]} "
                        f"vertices, the Franka housing and fingers have {expected_vertices}")
            tcp = xyz(pose["position"])
            for t in lists:
                if len(t["indices"]) % 3 or not t["indices"]:
                    problem(f"/grasps/best: {len(t['indices'])} indices, not triangles")
                far = max(sum((a - b) ** 2 for a, b in zip(xyz(q), tcp)) ** 0.5 for q in t["points"])
                if far > 0.2:
                    problem(f"/grasps/best: a hand vertex {far:.3f} m from g*'s TCP")
            print(f"check_mcap: g* archive #{best['archive_index']} at "
                  f"{[round(v, 6) for v in xyz(pose['position'])]} matches grasps.json")

    # The plan's transforms against plan.json.
    if plan is not None and "/tf" in messages:
        times = log_times["/tf"]
        if any(b <= a for a, b in zip(times, times[1:])):
            problem("/tf: log times do not increase")
        if abs(times[-1] - plan["duration_s"] * 1e9) > 1e3 * len(times):
            problem(f"/tf: last log time {times[-1]} ns, plan lasts {plan['duration_s']} s")

        def tcp_in_base(message):
            tf = {t["child_frame_id"]: t for t in message["transforms"]}
            chain = [f"panda_link{i}" for i in range(1, 9)] + ["panda_hand", "panda_hand_tcp"]
            pose = ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0))
            parent = "panda_link0"
            for child in chain:
                t = tf.get(child)
                if t is None or t["parent_frame_id"] != parent:
                    problem(f"/tf: no {parent} -> {child}")
                    return None
                pose = compose(pose, (xyz(t["translation"]), xyzw(t["rotation"])))
                parent = child
            obj = tf.get("object")
            want = plan["object_in_base"]
            if obj is None or obj["parent_frame_id"] != "panda_link0" or not close(
                xyz(obj["translation"]), want["position"], 1e-6
            ):
                problem("/tf: panda_link0 -> object differs from plan.json's object_in_base")
            return pose

        phases = [w["phase"] for w in plan["waypoints"]]
        for phase, target in [("grasp", "grasp_in_base"), ("lift", "lift_in_base")]:
            if phase not in phases:
                continue
            k = len(phases) - 1 - phases[::-1].index(phase)
            pose = tcp_in_base(messages["/tf"][k])
            want = plan[target]
            if pose is not None and (
                not close(pose[0], want["position"], 2e-3)
                or not same_rotation(pose[1], want["orientation"], 1e-4)
            ):
                problem(f"/tf: TCP at the end of {phase} is {pose}, plan.json's {target} is {want}")

    for p in problems:
        print(f"check_mcap: {mcap_path}: {p}", file=sys.stderr)
    if problems:
        return 1
    total = sum(len(v) for v in messages.values())
    print(f"check_mcap: OK {mcap_path}: {len(topics)} channels, {total} messages, "
          f"{n_points} points")
    return 0


if __name__ == "__main__":
    sys.exit(main())
