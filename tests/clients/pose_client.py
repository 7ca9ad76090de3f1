"""An independent client of the APF stack: subscribes to the pose topic of a running stack
with the official iceoryx2 Python package (0.10.0) and checks what it reads.

Usage: python3 pose_client.py RUN_ID MIN_SAMPLES TIMEOUT_S XMIN YMIN XMAX YMAX
Prints one JSON object: samples, first, last, monotonic, finite, inside, ended.
Exit 0 when at least MIN_SAMPLES poses were read, all finite, inside the world, with strictly
increasing sequence numbers; 1 otherwise.
"""

import ctypes
import json
import math
import sys
import time

import iceoryx2 as iox2


class PoseSample(ctypes.Structure):
    """planner::bus::PoseSample, field for field (repr(C))."""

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

    @staticmethod
    def type_name() -> str:
        """The type name the Rust side declares with #[type_name]."""
        return "apf::PoseSample"


def main() -> int:
    run_id = sys.argv[1]
    min_samples = int(sys.argv[2])
    timeout = float(sys.argv[3])
    xmin, ymin, xmax, ymax = (float(v) for v in sys.argv[4:8])
    iox2.set_log_level_from_env_or(iox2.LogLevel.Warn)
    config = iox2.config.default()
    config.global_cfg.prefix = iox2.FileName.new("apf_" + run_id + "_")
    node = iox2.NodeBuilder.new().config(config).create(iox2.ServiceType.Ipc)
    # The same settings as every Rust side (planner::bus): history 1, buffer 512, 2 publishers,
    # 8 subscribers.
    service = (
        node.service_builder(iox2.ServiceName.new("apf/pose"))
        .publish_subscribe(PoseSample)
        .history_size(1)
        .subscriber_max_buffer_size(512)
        .max_publishers(2)
        .max_subscribers(8)
        .open_or_create()
    )
    subscriber = service.subscriber_builder().create()
    seqs, first, last = [], None, None
    finite, inside, ended = True, True, False
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and not ended:
        while True:
            sample = subscriber.receive()
            if sample is None:
                break
            p = sample.payload().contents
            values = [p.sim_time, p.x, p.y, p.vx, p.vy, p.heading]
            finite = finite and all(math.isfinite(v) for v in values)
            inside = inside and xmin <= p.x <= xmax and ymin <= p.y <= ymax
            record = {"sequence": p.sequence, "x": p.x, "y": p.y, "sim_time": p.sim_time}
            first = first or record
            last = record
            seqs.append(p.sequence)
            if p.ended:
                ended = True
        time.sleep(0.01)
    monotonic = all(b > a for a, b in zip(seqs, seqs[1:]))
    print(json.dumps({
        "samples": len(seqs),
        "first": first,
        "last": last,
        "monotonic": monotonic,
        "finite": finite,
        "inside": inside,
        "ended": ended,
    }))
    ok = len(seqs) >= min_samples and monotonic and finite and inside
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
