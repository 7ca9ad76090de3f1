"""The APF stack's bus for Python: every sample type of `planner-bus` as a ctypes structure
(field for field, `#[repr(C)]`, with the iceoryx2 type name), the wire codes, the service
settings, and `connect(run_id)`, which opens the services of a run with the settings every
Rust side uses. Held to the Rust layout by a test of the stack (`tests/python_bus.rs`): sizes,
offsets, type names and service settings.

Needs the official iceoryx2 Python package, 0.10.0 (`pip install iceoryx2==0.10.0`).

    import apf_bus
    bus = apf_bus.connect("my-run")
    poses = bus.subscriber("apf/pose")
    sample = poses.receive()          # None or a sample; sample.payload().contents is a PoseSample
"""

import ctypes
import enum

MAX_OBSTACLES = 64
MAX_VERTICES = 16
FOOTPRINT_CAPACITY = 16
MAP_CAPACITY = 4096
MAX_KEY_POINTS = 64
MAX_BEAMS = 2048

# Service settings (planner-bus `topic.rs`): the same on every side, or iceoryx2 refuses to open.
HISTORY = 1
MAX_PUBLISHERS = 2
MAX_SUBSCRIBERS = 8
MAX_NOTIFIERS = MAX_PUBLISHERS + 2
BUFFER = 16
DEEP_BUFFER = 512


class Outcome(enum.IntEnum):
    """`PoseSample.ended` (0 while the run goes on)."""

    REACHED = 1
    COLLISION = 2
    LOCAL_MINIMUM = 3
    TIMEOUT = 4
    UNREACHABLE = 5
    INTERRUPTED = 6
    FAILED = 7


class Mode(enum.IntEnum):
    """`CommandSample.mode`, `StatusSample.mode` (0: none)."""

    APF = 1
    VIRTUAL_TARGET = 2
    DIRECT = 3
    CONTOUR = 4
    PATH = 5
    FUSION = 6
    WINDOW = 7
    RECOVERY = 8


class GiveUp(enum.IntEnum):
    """`CommandSample.give_up`, `StatusSample.give_up`."""

    PLANNING = 0
    LOCAL_MINIMUM = 1
    UNREACHABLE = 2


class Drive(enum.IntEnum):
    """`MapSample.drive`: how the robot moves."""

    HOLONOMIC = 0
    DIFFERENTIAL = 1


class ShapeKind(enum.IntEnum):
    """`WireObstacle.kind`."""

    CIRCLE = 0
    RECT = 1
    POLYGON = 2


def _sample(type_name):
    """A ctypes structure class whose `type_name()` is the Rust side's `#[type_name]`."""

    class Base(ctypes.Structure):
        @staticmethod
        def type_name() -> str:
            return type_name

    return Base


class PoseSample(_sample("apf::PoseSample")):
    _fields_ = [
        ("sequence", ctypes.c_uint64),
        ("sim_time", ctypes.c_double),
        ("x", ctypes.c_double),
        ("y", ctypes.c_double),
        ("heading", ctypes.c_double),
        ("vx", ctypes.c_double),
        ("vy", ctypes.c_double),
        ("v", ctypes.c_double),
        ("omega", ctypes.c_double),
        ("ended", ctypes.c_uint32),
        ("_reserved", ctypes.c_uint32),
    ]


class WireObstacle(_sample("apf::WireObstacle")):
    _fields_ = [
        ("id", ctypes.c_uint32),
        ("kind", ctypes.c_uint32),
        ("vertex_count", ctypes.c_uint32),
        ("_reserved", ctypes.c_uint32),
        ("cx", ctypes.c_double),
        ("cy", ctypes.c_double),
        ("angle", ctypes.c_double),
        ("ex", ctypes.c_double),
        ("ey", ctypes.c_double),
        ("vx", ctypes.c_double),
        ("vy", ctypes.c_double),
        ("vertices", (ctypes.c_double * 2) * MAX_VERTICES),
    ]


class ObstacleSample(_sample("apf::ObstacleSample")):
    _fields_ = [
        ("sequence", ctypes.c_uint64),
        ("sim_time", ctypes.c_double),
        ("count", ctypes.c_uint32),
        ("overflow", ctypes.c_uint32),
        ("obstacles", WireObstacle * MAX_OBSTACLES),
    ]


class MapRect(_sample("apf::MapRect")):
    _fields_ = [
        ("cx", ctypes.c_double),
        ("cy", ctypes.c_double),
        ("hx", ctypes.c_double),
        ("hy", ctypes.c_double),
    ]


class MapSample(_sample("apf::MapSample")):
    _fields_ = [
        ("min", ctypes.c_double * 2),
        ("max", ctypes.c_double * 2),
        ("start", ctypes.c_double * 2),
        ("goal", ctypes.c_double * 2),
        ("radius", ctypes.c_double),
        ("max_speed", ctypes.c_double),
        ("goal_tolerance", ctypes.c_double),
        ("dt", ctypes.c_double),
        ("drive", ctypes.c_uint32),
        ("map_cell_um", ctypes.c_uint32),
        ("max_reverse_speed", ctypes.c_double),
        ("max_turn_rate", ctypes.c_double),
        ("max_accel", ctypes.c_double),
        ("max_turn_accel", ctypes.c_double),
        ("footprint_count", ctypes.c_uint32),
        ("_reserved2", ctypes.c_uint32),
        ("footprint", (ctypes.c_double * 2) * FOOTPRINT_CAPACITY),
        ("seed", ctypes.c_uint64),
        ("count", ctypes.c_uint32),
        ("overflow", ctypes.c_uint32),
        ("rects", MapRect * MAP_CAPACITY),
    ]


class CommandSample(_sample("apf::CommandSample")):
    _fields_ = [
        ("answers", ctypes.c_uint64),
        ("vx", ctypes.c_double),
        ("vy", ctypes.c_double),
        ("v", ctypes.c_double),
        ("omega", ctypes.c_double),
        ("mode", ctypes.c_uint32),
        ("give_up", ctypes.c_uint32),
        ("local_minima", ctypes.c_uint32),
        ("mode_switches", ctypes.c_uint32),
        ("virtual_targets", ctypes.c_uint32),
        ("replans", ctypes.c_uint32),
        ("compute_s", ctypes.c_double),
    ]


class StatusSample(_sample("apf::StatusSample")):
    _fields_ = [
        ("sequence", ctypes.c_uint64),
        ("mode", ctypes.c_uint32),
        ("give_up", ctypes.c_uint32),
        ("f_att", ctypes.c_double * 2),
        ("f_rep", ctypes.c_double * 2),
        ("f_total", ctypes.c_double * 2),
        ("has_virtual_target", ctypes.c_uint32),
        ("key_point_count", ctypes.c_uint32),
        ("virtual_target", ctypes.c_double * 2),
        ("key_points_dropped", ctypes.c_uint32),
        ("rejected", ctypes.c_uint32),
        ("key_points", (ctypes.c_double * 2) * MAX_KEY_POINTS),
    ]


class ScanSample(_sample("apf::ScanSample")):
    """A laser scan with the fields of ROS's sensor_msgs/LaserScan, the pose it was taken from
    (the robot's centre and heading; `mount` in the robot frame) and its control step."""

    _fields_ = [
        ("sequence", ctypes.c_uint64),
        ("sim_time", ctypes.c_double),
        ("x", ctypes.c_double),
        ("y", ctypes.c_double),
        ("heading", ctypes.c_double),
        ("mount", ctypes.c_double * 2),
        ("angle_min", ctypes.c_float),
        ("angle_max", ctypes.c_float),
        ("angle_increment", ctypes.c_float),
        ("time_increment", ctypes.c_float),
        ("scan_time", ctypes.c_float),
        ("range_min", ctypes.c_float),
        ("range_max", ctypes.c_float),
        ("count", ctypes.c_uint32),
        ("ranges", ctypes.c_float * MAX_BEAMS),
    ]

    def beams(self):
        """(angle relative to the heading, range) of each beam."""
        return [
            (self.angle_min + i * self.angle_increment, self.ranges[i])
            for i in range(min(self.count, MAX_BEAMS))
        ]


SAMPLES = [
    PoseSample,
    WireObstacle,
    ObstacleSample,
    MapRect,
    MapSample,
    CommandSample,
    StatusSample,
    ScanSample,
]

# Each service: its payload type and its subscriber buffer.
TOPICS = {
    "apf/pose": (PoseSample, DEEP_BUFFER),
    "apf/obstacles": (ObstacleSample, BUFFER),
    "apf/command": (CommandSample, DEEP_BUFFER),
    "apf/map": (MapSample, BUFFER),
    "apf/status": (StatusSample, DEEP_BUFFER),
    "apf/scan": (ScanSample, BUFFER),
}


def prefix(run_id: str) -> str:
    """The iceoryx2 prefix of a run's files and services."""
    return "apf_" + run_id + "_"


def layout():
    """The layout of every sample type, as the test compares it with the Rust one."""
    out = {}
    for t in SAMPLES:
        out[t.__name__] = {
            "type_name": t.type_name(),
            "size": ctypes.sizeof(t),
            "align": ctypes.alignment(t),
            "fields": {name: getattr(t, name).offset for name, _ in t._fields_},
        }
    return out


def settings():
    """The service settings, as the test compares them with the Rust ones."""
    return {
        "history": HISTORY,
        "max_publishers": MAX_PUBLISHERS,
        "max_subscribers": MAX_SUBSCRIBERS,
        "max_notifiers": MAX_NOTIFIERS,
        "topics": {name: {"type": t.__name__, "buffer": b} for name, (t, b) in TOPICS.items()},
    }


class Bus:
    """The node of a Python client in one run, and its ports."""

    def __init__(self, iox2, node):
        self._iox2 = iox2
        self.node = node

    def service(self, topic: str):
        """The publish-subscribe service of `topic`, with the stack's settings."""
        payload, buffer = TOPICS[topic]
        return (
            self.node.service_builder(self._iox2.ServiceName.new(topic))
            .publish_subscribe(payload)
            .history_size(HISTORY)
            .subscriber_max_buffer_size(buffer)
            .max_publishers(MAX_PUBLISHERS)
            .max_subscribers(MAX_SUBSCRIBERS)
            .open_or_create()
        )

    def event(self, topic: str):
        """The event service beside `topic` (the publisher notifies it after sending)."""
        return (
            self.node.service_builder(self._iox2.ServiceName.new(topic))
            .event()
            .max_notifiers(MAX_NOTIFIERS)
            .max_listeners(MAX_SUBSCRIBERS)
            .open_or_create()
        )

    def subscriber(self, topic: str):
        return self.service(topic).subscriber_builder().create()

    def publisher(self, topic: str):
        return self.service(topic).publisher_builder().create()

    def listener(self, topic: str):
        return self.event(topic).listener_builder().create()


def connect(run_id: str) -> Bus:
    """Joins the bus of run `run_id` (its own iceoryx2 prefix)."""
    import iceoryx2 as iox2

    iox2.set_log_level_from_env_or(iox2.LogLevel.Warn)
    config = iox2.config.default()
    config.global_cfg.prefix = iox2.FileName.new(prefix(run_id))
    node = iox2.NodeBuilder.new().config(config).create(iox2.ServiceType.Ipc)
    return Bus(iox2, node)


if __name__ == "__main__":
    import json

    print(json.dumps({"layout": layout(), "settings": settings()}))
