"""Service round trips on loopback: prints one JSON object.

observation_rtt_ms_*: a query to a real perception service process returning its last Observation (two
2048-point clouds with normals, plus the merged scene), decoded by the client. inprocess_ms_median: the
same reply made and decoded in-process (the service handler + codec, no Zenoh). rtt_2mb_ms_median: the
same query with clouds sized so the reply is ~2 MB. loss_detect_ms: SIGKILL of the service -> the
runtime's liveliness monitor reports it (median of several kills).

    PYTHONPATH=. python benchmarks/services.py
"""
from __future__ import annotations

import json
import os
import platform
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml
import zenoh

from hw.types import CameraIntrinsics, Frame
from perception.messages import decode_observation, encode_frame
from perception.service import PerceptionClient, PerceptionService
from runtime.services.config import ServicesConfig
from transport.keys import Keys
from transport.liveliness import ServiceMonitor
from transport.rpc import Client
from transport.zenoh_config import client_config

ROOT = Path(__file__).resolve().parents[1]
CALLS = 500
KILLS = 5


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def frame() -> Frame:
    """A camera 1 m above two 200 x 200-pixel patches (40000 points each)."""
    h, w = 480, 640
    pose = np.diag([1.0, -1.0, -1.0, 1.0])
    pose[2, 3] = 1.0
    depth, labels = np.full((h, w), np.inf, np.float32), np.zeros((h, w), np.int32)
    ramp = 0.0002 * np.arange(200, dtype=np.float32)[:, None]
    depth[100:300, 80:280], labels[100:300, 80:280] = 0.8 - ramp, 1
    depth[150:350, 360:560], labels[150:350, 360:560] = 0.7 - ramp, 2
    return Frame("bench", 0.0, np.zeros((h, w, 3), np.uint8), depth, CameraIntrinsics(w, h, 600, 600, w / 2, h / 2),
                 pose, labels, {1: "piece_0", 2: "piece_1"})


def config(folder: Path, n_points: int) -> tuple[Path, ServicesConfig]:
    section = {"launch": "external", "prefix": f"bench{os.getpid()}",
               "perception": {"endpoint": f"tcp/127.0.0.1:{free_port()}", "n_points": n_points},
               "affordance": {"endpoint": f"tcp/127.0.0.1:{free_port()}"}}
    path = folder / f"robot_{n_points}.yaml"
    path.write_text(yaml.safe_dump({"services": section}))
    return path, ServicesConfig.model_validate(section)


def serve(path: Path) -> subprocess.Popen:
    proc = subprocess.Popen([sys.executable, "-m", "runtime.services.serve", "perception", str(path)],
                            stdout=subprocess.PIPE, env=dict(os.environ, PYTHONPATH=str(ROOT)), cwd=ROOT)
    assert b"ready" in proc.stdout.readline()
    return proc


def timed(call, n: int) -> list[float]:
    out = []
    for _ in range(n):
        start = time.perf_counter()
        call()
        out.append((time.perf_counter() - start) * 1e3)
    return out


def query_rtts(folder: Path, n_points: int) -> tuple[list[float], int, list[float], list[float]]:
    """(RTTs ms, reply bytes, in-process ms, loss detection ms) for a service making n_points clouds."""
    path, services = config(folder, n_points)
    keys = Keys(services.prefix)
    with zenoh.open(client_config(services.endpoints(("perception",)))) as session:
        monitor = ServiceMonitor(session, keys, ("perception",))
        proc = serve(path)
        try:
            assert monitor.wait_alive(10) == []
            client = Client(session)
            PerceptionClient(client, keys, 10.0).observe(frame())
            reply = client.call(keys.latest_observation, b"", 5.0)
            timed(lambda: decode_observation(client.call(keys.latest_observation, b"", 5.0)), 20)  # warm up
            rtts = timed(lambda: decode_observation(client.call(keys.latest_observation, b"", 5.0)), CALLS)
            local = PerceptionService(services.perception, recording=None)
            local.observe(encode_frame(frame()))
            inprocess = timed(lambda: decode_observation(local.latest(b"")), CALLS)
            losses = []
            for _ in range(KILLS):
                proc.send_signal(signal.SIGKILL)
                killed = time.monotonic()
                proc.wait()
                while not monitor.lost():
                    time.sleep(0.0005)
                losses.append((monitor.lost_at("perception") - killed) * 1e3)
                proc = serve(path)
                assert monitor.wait_alive(10) == []
        finally:
            proc.kill()
            proc.wait()
            monitor.close()
    return rtts, len(reply), inprocess, losses


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        rtts, size, inprocess, losses = query_rtts(Path(tmp), 2048)
        big_n = 2 * 1024 * 1024 // 144  # 2 parts x (points + normals) + the scene: 144 bytes per point
        big_rtts, big_size, _, _ = query_rtts(Path(tmp), big_n)
    print(json.dumps({
        "observation_rtt_ms_median": round(statistics.median(rtts), 3),
        "observation_rtt_ms_p99": round(float(np.percentile(rtts, 99)), 3),
        "inprocess_ms_median": round(statistics.median(inprocess), 3),
        "rtt_2mb_ms_median": round(statistics.median(big_rtts), 3),
        "loss_detect_ms": round(statistics.median(losses), 3),
        "loss_detect_ms_max": round(max(losses), 3),
        "targets": {"observation_rtt_ms_median": 2.0, "loss_detect_ms": 1000.0},
        "conditions": {
            "machine": platform.machine(), "cpus": os.cpu_count(), "python": platform.python_version(),
            "zenoh": "eclipse-zenoh 1.10.2", "transport": "tcp/127.0.0.1, peer, scouting off",
            "observation_reply_bytes": size, "points_per_part": 2048, "dtype": "float64",
            "big_reply_bytes": big_size, "big_points_per_part": big_n, "calls": CALLS, "kills": KILLS,
            "rtt_includes": "query + reply over Zenoh + decoding the Observation (validation included)",
            "inprocess_includes": "service handler + decoding, no Zenoh",
        },
    }))


if __name__ == "__main__":
    main()
