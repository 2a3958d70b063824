"""The vision worker end to end with the synthetic camera: frame rate, latency, service-side cost.

The service's side is emulated: a TCP pose published every 4 ms and ``poll()`` called each
cycle. Printed per requested rate: observations per second, found share, latency from capture
(the TCP pose the frame was rendered from) to ``poll()`` returning it, and the cost of one
``poll()`` and one ``publish_tcp_pose()`` call on the service side. Those last figures are taken
right after a 4 ms sleep, as in the service; on this 2-vCPU VM any Python code is 10-30x slower
just after waking (one struct.pack_into: 0.4 µs hot, 12 µs after a 4 ms sleep).

    python benchmarks/bench_vision_worker.py [--seconds 5] [--fps 30 90]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from fvs_rsi.config import PoseConfig, VisionConfig
from fvs_rsi.pose import invert, make_transform
from fvs_rsi.vision.worker import VisionWorker
from sim.synthetic_camera import SyntheticSourceFactory

# Camera 0.6 m in front of the default [vision.synthetic] hole (base x = 2.4 m, z = 1.1 m).
R_BASE_CAM = np.column_stack(([0.0, -1.0, 0.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0]))
MOUNT = PoseConfig(b=90.0)


def run(fps: int, seconds: float) -> None:
    vision = VisionConfig(source="synthetic", fps=fps)
    worker = VisionWorker(vision, MOUNT, source_factory=SyntheticSourceFactory(vision))
    t_tcp = make_transform(R_BASE_CAM, (1.8, 0.05, 1.1)) @ invert(worker.t_tcp_cam)
    worker.start()
    try:
        while worker.poll() is None:  # wait for the process to come up
            worker.publish_tcp_pose(time.monotonic(), t_tcp)
            time.sleep(0.004)
        latency, poll_ns, pub_ns, found = [], [], [], 0
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            t0 = time.perf_counter_ns()
            obs = worker.poll()
            t1 = time.perf_counter_ns()
            worker.publish_tcp_pose(time.monotonic(), t_tcp)
            t2 = time.perf_counter_ns()
            poll_ns.append(t1 - t0)
            pub_ns.append(t2 - t1)
            if obs is not None:
                latency.append(time.monotonic() - obs.capture_time_s)
                found += obs.found
            time.sleep(0.004)
    finally:
        worker.stop()
    lat = np.array(latency) * 1e3
    print(
        f"fps {fps}: {len(lat) / seconds:.1f} observations/s, found {found}/{len(lat)}, "
        f"latency capture->poll median {np.median(lat):.1f} ms (p95 {np.percentile(lat, 95):.1f}); "
        f"poll() median {np.median(poll_ns) / 1e3:.1f} us "
        f"(p99 {np.percentile(poll_ns, 99) / 1e3:.1f}), "
        f"publish_tcp_pose() median {np.median(pub_ns) / 1e3:.1f} us "
        f"(p99 {np.percentile(pub_ns, 99) / 1e3:.1f})"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=5.0)
    parser.add_argument("--fps", type=int, nargs="+", default=[30, 90])
    args = parser.parse_args()
    for fps in args.fps:
        run(fps, args.seconds)


if __name__ == "__main__":
    main()
