"""Decoding what teleglove gives Foxglove: protobuf messages by the schema they come with, frame trees."""

from __future__ import annotations

import math

from google.protobuf import descriptor_pb2, descriptor_pool, message_factory


def message_class(schema_name: str, file_descriptor_set: bytes):
    """The protobuf message class of `schema_name`, built only from the schema's own FileDescriptorSet."""
    fds = descriptor_pb2.FileDescriptorSet.FromString(file_descriptor_set)
    pool = descriptor_pool.DescriptorPool()
    for f in fds.file:
        pool.Add(f)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(schema_name))


def z_angle(rotation) -> float:
    """The angle (rad) of a rotation about z, from its quaternion; asserts it is one."""
    assert abs(rotation.x) < 1e-12 and abs(rotation.y) < 1e-12, rotation
    return 2.0 * math.atan2(rotation.z, rotation.w)


def check_tree(transforms, root: str = "world") -> dict[str, str]:
    """Every frame's parent; asserts a tree rooted at `root` with unit quaternions and finite translations."""
    parent = {}
    for t in transforms:
        assert t.child_frame_id not in parent, f"{t.child_frame_id} twice"
        parent[t.child_frame_id] = t.parent_frame_id
        q = t.rotation
        assert abs(q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w - 1.0) < 1e-9
        assert all(math.isfinite(v) for v in (t.translation.x, t.translation.y, t.translation.z))
    for frame in parent:
        seen = set()
        while frame != root:
            assert frame not in seen, "cycle"
            seen.add(frame)
            assert frame in parent, f"{frame} does not lead to {root}"
            frame = parent[frame]
    return parent


def moving_shapes(robot_file) -> int:
    """How many capsules and spheres the robot file's `[collision]` section puts on moving bodies (not the base)."""
    import tomllib

    with open(robot_file, "rb") as f:
        collision = tomllib.load(f).get("collision", {})
    shapes = collision.get("capsule", []) + collision.get("sphere", [])
    return sum(1 for s in shapes if s["body"] != "base")


def check_scene(update, n_links: int) -> float:
    """Checks one `foxglove.SceneUpdate` of a robot's collision scene: `n_links` link entities (a capsule: one
    cylinder and two spheres, or a sphere), all in the world frame, the distance text; returns its distance, m."""
    kinds = {}
    distance = None
    for e in update.entities:
        meta = {m.key: m.value for m in e.metadata}
        kinds.setdefault(meta["kind"], []).append(e)
        assert e.frame_id == "world", e.id
        if meta["kind"] == "link":
            assert (len(e.cylinders), len(e.spheres)) in ((1, 2), (0, 1)), e.id
            for s in e.spheres:
                assert s.size.x > 0 and math.isfinite(s.pose.position.x), e.id
        if meta["kind"] == "distance":
            distance = float(meta["distance_m"])
            assert e.texts[0].text.startswith("d = "), e.texts[0].text
    assert len(kinds["link"]) == n_links, (len(kinds["link"]), n_links)
    assert len(kinds["distance"]) == 1
    assert distance is not None and math.isfinite(distance)
    return distance
