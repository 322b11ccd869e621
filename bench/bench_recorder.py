"""Recorder throughput: 1280x1024 mono8 at 30 fps + 10 kHz two-channel blocks + state topics.

Run: .venv/bin/python bench/bench_recorder.py [--duration-s 30]   (the issue's target: 300)

A publisher process sends, for the duration: /camera/image_raw (sensor_msgs/Image,
1280x1024 mono8, 30 Hz, reliable), /shaker/accel (std_msgs/Float64MultiArray, 2 x 1000
samples per 0.1 s block = 10 kHz two-channel), /shaker/state (Float64MultiArray, 8
values, 100 Hz) and /spinners/state (Float64MultiArray, 12 values, 30 Hz). The
recorder (spinner_lab.recorder, its own process) records them, twice in the same run
(``--at-once``: both at the same time, on the same messages and load): with the
session's own MCAP chunk writer (zstd level 1), and with mcap's stock
``mcap.writer.Writer`` in its place (zstd at its fixed level 3; the same file layout).
Printed for each: messages sent vs recorded (drops), the recorder's CPU (% of one core),
MiB recorded per CPU-second, peak RSS, payload and file write rates, the load average;
then the storage-only baselines, in MiB per CPU-second: the same camera payload written
without DDS by mcap's stock Writer, by the session's own writer, and by plain file writes.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
SPINNER_LAB = ROOT / "ros2_ws" / "src" / "spinner_lab"
sys.path.insert(0, str(SPINNER_LAB))

WIDTH, HEIGHT, FPS = 1280, 1024, 30.0
ACCEL_BLOCK, ACCEL_RATE_HZ = 1000, 10.0
TOPICS = {  # topic: rate in Hz
    "/camera/image_raw": FPS,
    "/shaker/accel": ACCEL_RATE_HZ,
    "/shaker/state": 100.0,
    "/spinners/state": 30.0,
}


def synthetic_frames(n: int) -> list[np.ndarray]:
    """Camera-like frames: smooth illumination, two dark blobs, sensor noise (compressible like real ones)."""
    rng = np.random.default_rng(1)
    v, u = np.mgrid[0:HEIGHT, 0:WIDTH]
    base = 170 + 30 * np.cos((u - WIDTH / 2) / WIDTH * 2.5) * np.cos((v - HEIGHT / 2) / HEIGHT * 2.5)
    frames = []
    for k in range(n):
        img = base.copy()
        for cx in (500 + 3 * k, 780 - 3 * k):
            img[(u - cx) ** 2 + (v - 512) ** 2 < 110**2] = 40
        img += rng.normal(0, 2.0, img.shape)
        frames.append(np.clip(img, 0, 255).astype(np.uint8))
    return frames


def serialized_payloads() -> dict[str, list[bytes]]:
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import Image
    from std_msgs.msg import Float64MultiArray

    out: dict[str, list[bytes]] = {"/camera/image_raw": []}
    for k, frame in enumerate(synthetic_frames(8)):
        msg = Image(height=HEIGHT, width=WIDTH, encoding="mono8", step=WIDTH)
        msg.header.frame_id, msg.header.stamp.sec = "camera", k
        msg.data = frame.tobytes()
        out["/camera/image_raw"].append(serialize_message(msg))
    t = np.arange(2 * ACCEL_BLOCK) / 10_000.0
    out["/shaker/accel"] = [serialize_message(Float64MultiArray(data=list(np.sin(2 * np.pi * 90 * t + k))))
                            for k in range(4)]
    out["/shaker/state"] = [serialize_message(Float64MultiArray(data=[float(k)] * 8)) for k in range(4)]
    out["/spinners/state"] = [serialize_message(Float64MultiArray(data=[float(k)] * 12)) for k in range(4)]
    return out


def run_publisher(duration_s: float, subscribers: int) -> None:
    """The publisher process: pre-serialized messages at their rates, after the recorders matched."""
    import rclpy
    from rclpy.node import Node
    from rclpy.qos import QoSProfile
    from sensor_msgs.msg import Image
    from std_msgs.msg import Float64MultiArray

    payloads = serialized_payloads()
    rclpy.init()
    node = Node("bench_publisher")
    from spinner_common.node_utils import DATA_QOS_DEPTH  # the history depth the project's nodes publish with

    pubs = {name: node.create_publisher(Image if "image" in name else Float64MultiArray, name,
                                        QoSProfile(depth=DATA_QOS_DEPTH)) for name in TOPICS}
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline and min(p.get_subscription_count() for p in pubs.values()) < subscribers:
        rclpy.spin_once(node, timeout_sec=0.05)
    time.sleep(0.5)
    sent = dict.fromkeys(TOPICS, 0)
    start = time.monotonic()
    next_due = dict.fromkeys(TOPICS, start)
    while True:
        now = time.monotonic()
        if now - start >= duration_s:
            break
        for name, rate in TOPICS.items():
            if now >= next_due[name]:
                data = payloads[name]
                pubs[name].publish(data[sent[name] % len(data)])
                sent[name] += 1
                next_due[name] += 1.0 / rate
        time.sleep(max(0.0, min(next_due.values()) - time.monotonic()))
    print(json.dumps({"sent": sent, "elapsed_s": time.monotonic() - start}), flush=True)
    time.sleep(1.0)
    node.destroy_node()
    rclpy.shutdown()


def proc_cpu_s(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def proc_rss_mb(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    return 0.0


def run_recorder_with_stock_writer(argv: list[str]) -> int:
    """The recorder with mcap's stock Writer in place of the session's own chunk writer."""
    from mcap.writer import CompressionType, Writer
    from spinner_lab import recorder
    from spinner_lab.session import mcap_io

    class StockWriter(Writer):
        def __init__(self, stream, *, chunk_size_bytes: int, compression: str = "zstd", zstd_level: int = 1) -> None:
            super().__init__(stream, chunk_size=chunk_size_bytes,
                             compression=CompressionType.ZSTD if compression == "zstd" else CompressionType.NONE)

    mcap_io.ChunkedMcapWriter = StockWriter
    return recorder.main(argv)


def record_together(writers: tuple[str, ...], duration_s: float, env: dict[str, str], tmp: Path) -> dict[str, dict]:
    """Record the target load with one recorder per writer ("session", "mcap") at once; their figures."""
    bags = {w: tmp / f"bench_{w}" for w in writers}
    recorders = {}
    for writer, bag in bags.items():
        cmd = ([sys.executable, "-m", "spinner_lab.recorder"] if writer == "session"
               else [sys.executable, __file__, "--stock-writer-recorder", "--"])
        recorders[writer] = subprocess.Popen([*cmd, "--out", str(bag), "--topics", *TOPICS, "--discovery-period-s",
                                              "0.2"], env=env, stderr=subprocess.PIPE, text=True)
    publisher = subprocess.Popen([sys.executable, __file__, "--publisher", "--duration-s", str(duration_s),
                                  "--subscribers", str(len(writers))], env=env, stdout=subprocess.PIPE, text=True)
    peak_rss = dict.fromkeys(writers, 0.0)
    cpu0: dict[str, float] = {}
    t_cpu0 = None
    while publisher.poll() is None:
        time.sleep(0.5)
        for writer, rec in recorders.items():
            peak_rss[writer] = max(peak_rss[writer], proc_rss_mb(rec.pid))
        if t_cpu0 is None and all(sum(p.stat().st_size for p in b.glob("*.mcap")) > 2**20 for b in bags.values()):
            cpu0 = {w: proc_cpu_s(r.pid) for w, r in recorders.items()}  # data is flowing into every bag
            t_cpu0 = time.monotonic()
    cpu1 = {w: proc_cpu_s(r.pid) for w, r in recorders.items()}
    t_cpu1 = time.monotonic()
    load = os.getloadavg()[0]
    report = json.loads(publisher.stdout.read().strip().splitlines()[-1])
    time.sleep(1.0)
    from spinner_lab.session import SessionReader

    out = {}
    sizes = {t: len(p[0]) for t, p in serialized_payloads().items()}
    for writer, rec in recorders.items():
        rec.send_signal(subprocess.signal.SIGINT)
        _, rec_err = rec.communicate(timeout=120)
        if rec.returncode != 0:
            raise RuntimeError(f"recorder ({writer} writer) failed:\n{rec_err}")
        reader = SessionReader(bags[writer])
        counts = reader.message_counts()
        elapsed = report["elapsed_s"]
        window = t_cpu1 - (t_cpu0 or t_cpu1 - elapsed)
        out[writer] = {
            "sent": report["sent"], "counts": counts, "elapsed_s": elapsed, "peak_rss": peak_rss[writer],
            "cpu_pct": 100 * (cpu1[writer] - cpu0.get(writer, 0.0)) / window,
            "dropped": reader.bag_metadata.custom_data.get("spinner_lab.dropped_messages", "?"),
            "payload_mb": sum(sizes[t] * n for t, n in report["sent"].items()) / 2**20,
            "recorded_mb": sum(sizes[t] * counts.get(t, 0) for t in sizes) / 2**20,
            "file_mb": sum(p.stat().st_size for p in reader.files) / 2**20, "load": load,
        }
    return out


def print_recording(name: str, r: dict) -> float:
    """Print one recording's figures; returns its MiB of payload per CPU-second."""
    elapsed = r["elapsed_s"]
    print(f"{name}:")
    for topic, n_sent in r["sent"].items():
        n = r["counts"].get(topic, 0)
        print(f"  {topic:<20} sent {n_sent:6d}  recorded {n:6d}  lost {n_sent - n:4d}")
    total_lost = sum(n - r["counts"].get(t, 0) for t, n in r["sent"].items())
    rate = (r["recorded_mb"] / elapsed) / (r["cpu_pct"] / 100)
    print(f"  messages lost: {total_lost} (recorder-counted drops: {r['dropped']})")
    print(f"  recorder CPU: {r['cpu_pct']:.0f} % of one core; peak RSS {r['peak_rss']:.0f} MiB")
    print(f"  payload rate: {r['payload_mb'] / elapsed:.1f} MiB/s; file write rate {r['file_mb'] / elapsed:.1f} MiB/s "
          f"(compression ratio {r['recorded_mb'] / r['file_mb']:.2f})")
    print(f"  recorder (DDS + storage): {rate:.0f} MiB recorded per CPU-second")
    return rate


def baseline_rates(payloads: dict[str, list[bytes]], seconds: float, tmp: Path) -> dict[str, float]:
    """MiB per CPU-second of writing the camera frames of ``seconds`` without DDS, three ways."""
    from mcap.writer import CompressionType, Writer
    from spinner_lab.session.mcap_writer import ChunkedMcapWriter

    frames = [payloads["/camera/image_raw"][k % 8] for k in range(int(FPS * seconds))]
    total_mib = sum(len(f) for f in frames) / 2**20
    rates = {}
    t0 = time.process_time()
    with open(tmp / "stock.mcap", "wb") as f:
        w = Writer(f, chunk_size=768 * 1024, compression=CompressionType.ZSTD)
        w.start(profile="ros2")
        sid = w.register_schema("sensor_msgs/msg/Image", "ros2msg", b"")
        cid = w.register_channel("/camera/image_raw", "cdr", sid)
        for i, data in enumerate(frames):
            w.add_message(cid, log_time=i, data=data, publish_time=i)
        w.finish()
    rates["mcap stock Writer, zstd 3"] = total_mib / (time.process_time() - t0)
    t0 = time.process_time()
    with open(tmp / "session.mcap", "wb") as f:
        w = ChunkedMcapWriter(f, chunk_size_bytes=768 * 1024, zstd_level=1)
        w.start("ros2", "bench")
        sid = w.register_schema("sensor_msgs/msg/Image", "ros2msg", b"")
        cid = w.register_channel("/camera/image_raw", "cdr", sid, {})
        for i, data in enumerate(frames):
            w.add_message(cid, i, data, i)
        w.finish()
    rates["session MCAP writer, zstd 1"] = total_mib / (time.process_time() - t0)
    t0 = time.process_time()
    with open(tmp / "baseline.raw", "wb") as f:
        for data in frames:
            f.write(data)
        f.flush()
    rates["plain file write"] = total_mib / (time.process_time() - t0)
    return rates


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration-s", type=float, default=30.0, help="length of each recording")
    parser.add_argument("--at-once", action="store_true",
                        help="record with both writers at the same time (same messages, same load; twice the CPU)")
    parser.add_argument("--subscribers", type=int, default=1, help=argparse.SUPPRESS)
    parser.add_argument("--publisher", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--stock-writer-recorder", action="store_true", help=argparse.SUPPRESS)
    args, rest = parser.parse_known_args()
    if args.publisher:
        run_publisher(args.duration_s, args.subscribers)
        return 0
    if args.stock_writer_recorder:
        return run_recorder_with_stock_writer(rest[1:] if rest[:1] == ["--"] else rest)
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    os.environ.setdefault("ROS_DOMAIN_ID", str(1 + os.getpid() % 100))
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(SPINNER_LAB), os.environ.get("PYTHONPATH", "")])}
    with tempfile.TemporaryDirectory(prefix="bench_recorder_") as tmp_name:
        tmp = Path(tmp_name)
        try:
            if args.at_once:
                both = record_together(("session", "mcap"), args.duration_s, env, tmp)
            else:
                both = {**record_together(("session",), args.duration_s, env, tmp),
                        **record_together(("mcap",), args.duration_s, env, tmp)}
        except RuntimeError as exc:
            print(exc, file=sys.stderr)
            return 1
        baselines = baseline_rates(serialized_payloads(), min(args.duration_s, 10.0), tmp)
    own, stock = both["session"], both["mcap"]
    print(f"duration: {own['elapsed_s']:.1f} s (requested {args.duration_s:g} s), "
          f"{'both recorders at once' if args.at_once else 'one recording after the other'}")
    recorder_rate = print_recording(f"recorder, session MCAP writer (zstd 1), load average {own['load']:.1f}", own)
    stock_rate = print_recording(f"recorder, mcap stock Writer (zstd 3), load average {stock['load']:.1f}", stock)
    print(f"session writer / stock Writer: {recorder_rate / stock_rate:.2f} x the MiB per CPU-second, "
          f"{own['cpu_pct']:.0f} % vs {stock['cpu_pct']:.0f} % of one core at the target")
    for name, rate in baselines.items():
        print(f"  baseline {name:<28} {rate:7.0f} MiB/CPU-s  (recorder / baseline = {recorder_rate / rate:.2f})")
    print(f"load average now: {', '.join(f'{x:.1f}' for x in os.getloadavg())} (1, 5, 15 min)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
