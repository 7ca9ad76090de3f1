"""Prints the poses of a running stack until its run ends:
python3 print_poses.py RUN_ID [SECONDS] (give up after SECONDS; Ctrl-C to stop)."""

import sys
import time

import apf_bus

poses = apf_bus.connect(sys.argv[1]).subscriber("apf/pose")
deadline = time.monotonic() + float(sys.argv[2]) if len(sys.argv) > 2 else float("inf")
while time.monotonic() < deadline:
    sample = poses.receive()
    if sample is None:
        time.sleep(0.01)
        continue
    p = sample.payload().contents
    print(f"step {p.sequence} t={p.sim_time:.2f} s at ({p.x:.3f}, {p.y:.3f})", flush=True)
    if p.ended:
        print("the run ended:", apf_bus.Outcome(p.ended).name.lower())
        break
