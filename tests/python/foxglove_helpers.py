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
