"""Many viewers through Mosquitto: N MQTT-over-WebSocket subscribers (in separate client processes) of the
compact orientation topic at 30 Hz, the gateway publishing the simulator to the broker.

    python -m benchmarks mqtt            (or python -m benchmarks.bench_mqtt [VIEWERS ...])

Honest measuring (../shared/notes/websocket-fanout.md):
- the load client costs less than what it measures: each process holds its viewers as plain non-blocking
  sockets (no asyncio task or timer per message), does the WebSocket and MQTT handshakes by hand, and finds
  `seq`/`rx` in the byte stream with one regular expression; one viewer in PROBE_EVERY is read at once
  (epoll) for the latency, the others in a sweep every SWEEP_S; its CPU is printed too;
- every viewer stops at one wall-clock instant (END); each counts the messages it received whose `rx`
  (the gateway's stamp) lies in [START, END], against what the gateway published with `rx` in that window
  (the gateway's runner logs every compact message it hands to the publisher), and the worst viewer is
  reported, not the mean;
- the machine's load: busy cores from /proc/stat over the window, minus broker, gateway and clients.
Loopback only; every loop is bounded in count and time.
"""

from __future__ import annotations

import base64
import json
import os
import re
import select
import shutil
import socket
import struct
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from benchmarks.machine import machine_busy_s, open_window, proc_cpu_s

ROOT = Path(__file__).resolve().parent.parent
DEPLOY = ROOT / "deploy" / "mosquitto"
CLIENT_PROCESSES = 4
RATE_HZ = 30.0
SOURCE = "sim:motion@100"
DURATION_S = 10.0
WARMUP_S = 2.0
GATEWAY_USER, GATEWAY_PASSWORD = "imuscope-gateway", "bench-secret"
TOPIC = "imuscope/main/q"
SEQ_RX = re.compile(rb'"seq":(\d+),"t":[^,]*,"rx":([0-9.]+),"q"')
PROBE_EVERY = 20  # one viewer in 20 is read at once and measures latency
SWEEP_S = 0.1  # the other viewers are read every 100 ms
SETUP_TIMEOUT_S = 120.0


# --- processes ---------------------------------------------------------------------------------------

def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_port(port: int, proc: subprocess.Popen, timeout_s: float = 15.0) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and proc.poll() is None:
        with socket.socket() as s:
            if s.connect_ex(("127.0.0.1", port)) == 0:
                return
        time.sleep(0.05)
    raise RuntimeError(f"nothing listens on {port}")


def start_mosquitto(workdir: Path) -> tuple[subprocess.Popen, int, int]:
    """Debian's mosquitto with deploy/mosquitto's configuration on free loopback ports."""
    binary = shutil.which("mosquitto") or "/usr/sbin/mosquitto"
    tcp, ws = free_port(), free_port()
    passwd = workdir / "passwd"
    passwd.write_text(f"{GATEWAY_USER}:{GATEWAY_PASSWORD}\n")
    subprocess.run(["mosquitto_passwd", "-U", str(passwd)], check=True, timeout=10)
    text = (DEPLOY / "mosquitto.conf").read_text()
    for pattern, line in ((r"^listener 1883$", f"listener {tcp} 127.0.0.1"), (r"^listener 9001$", f"listener {ws} 127.0.0.1"),
                          (r"^password_file .*$", f"password_file {passwd}"), (r"^acl_file .*$", f"acl_file {DEPLOY / 'acl'}")):
        text = re.sub(pattern, line, text, flags=re.MULTILINE)
    if os.geteuid() == 0:
        text += "user root\n"
    conf = workdir / "mosquitto.conf"
    conf.write_text(text)
    proc = subprocess.Popen([binary, "-c", str(conf)], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    wait_port(tcp, proc)
    wait_port(ws, proc)
    return proc, tcp, ws


# --- the gateway: a runner publishing the simulator (what `python -m gateway --mqtt` does) --------------

def run_gateway(broker_port: int, log_path: str) -> None:
    """Runs until SIGTERM; then writes [[seq, rx], ...] of every compact message published to log_path."""
    import asyncio
    import signal

    from gateway.assemble import assemble_stream
    from gateway.outputs import mqtt as mqtt_publisher
    from gateway.serve.server import serve_streams
    from gateway.sources import open_source

    published: list[tuple[int, float]] = []
    compact = mqtt_publisher.compact_sample

    def logged_compact_sample(sample):
        published.append((sample["seq"], sample["rx"]))
        return compact(sample)

    mqtt_publisher.compact_sample = logged_compact_sample  # the tap looks the function up at each call

    async def main() -> None:
        asyncio.get_running_loop().add_signal_handler(signal.SIGTERM, asyncio.current_task().cancel)
        source, _ = open_source(SOURCE)
        gateway = assemble_stream(source, filter_name="vqf")
        settings = mqtt_publisher.MqttSettings("127.0.0.1", broker_port, "imuscope", user=GATEWAY_USER,
                                               password=GATEWAY_PASSWORD, rate_hz=RATE_HZ)
        mqtt_publisher.add_publishers(settings, [gateway])  # opened once the port is bound, closed with it
        await serve_streams([gateway], "127.0.0.1", 0, on_ready=lambda port: print("ready", flush=True))

    try:
        asyncio.run(main())
    except asyncio.CancelledError:
        pass
    Path(log_path).write_text(json.dumps(published))


# --- the load client -----------------------------------------------------------------------------------

def _mqtt_packet(kind: int, body: bytes) -> bytes:
    length, encoded = len(body), bytearray()
    while True:
        byte, length = length % 128, length // 128
        encoded.append(byte | (0x80 if length else 0))
        if not length:
            break
    return bytes([kind]) + bytes(encoded) + body


def _ws_frame(payload: bytes) -> bytes:
    """A masked binary frame (a client must mask), payload under 126 bytes."""
    mask = os.urandom(4)
    return bytes([0x82, 0x80 | len(payload)]) + mask + bytes(b ^ mask[i % 4] for i, b in enumerate(payload))


def _string(text: str) -> bytes:
    return struct.pack("!H", len(text)) + text.encode()


def open_viewer(port: int, index: int) -> tuple[socket.socket, bytes]:
    """A subscriber of TOPIC over MQTT-over-WebSocket; returns the socket and the bytes read past SUBACK."""
    s = socket.create_connection(("127.0.0.1", port), timeout=30)
    key = base64.b64encode(os.urandom(16)).decode()
    s.sendall((f"GET /mqtt HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
               f"Sec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\nSec-WebSocket-Protocol: mqtt\r\n\r\n").encode())
    connect = _mqtt_packet(0x10, _string("MQTT") + bytes([4, 0x02]) + struct.pack("!H", 0)
                           + _string(f"bench-{os.getpid()}-{index}"))  # clean session, no keepalive pings
    subscribe = _mqtt_packet(0x82, struct.pack("!H", 1) + _string(TOPIC) + b"\x00")
    received = b""
    while b"\r\n\r\n" not in received:
        received += _recv_or_fail(s)
    if not received.startswith(b"HTTP/1.1 101"):
        raise ConnectionError(received.split(b"\r\n", 1)[0].decode(errors="replace"))
    s.sendall(_ws_frame(connect) + _ws_frame(subscribe))
    received = received.split(b"\r\n\r\n", 1)[1]
    while b"\x90\x03\x00\x01" not in received:  # SUBACK of packet 1
        received += _recv_or_fail(s)
    s.setblocking(False)
    return s, received.split(b"\x90\x03\x00\x01", 1)[1][1:]


def _recv_or_fail(s: socket.socket) -> bytes:
    data = s.recv(65536)
    if not data:
        raise ConnectionError("closed during the handshake")
    return data


class ViewerCount:
    __slots__ = ("received", "tail")

    def __init__(self) -> None:
        self.received = 0
        self.tail = b""


def _read(s: socket.socket, viewer: ViewerCount, start: float, end: float, latencies: list | None) -> None:
    """Whatever the socket holds now; counts the messages stamped in [start, end]."""
    while True:
        try:
            data = s.recv(262144)
        except (BlockingIOError, ConnectionError):
            return
        if not data:
            return
        received_at = time.time()
        buffer = viewer.tail + data
        last = 0
        for match in SEQ_RX.finditer(buffer):
            last = match.end()
            rx = float(match.group(2))
            if start <= rx <= end:
                viewer.received += 1
                if latencies is not None:
                    latencies.append((received_at - rx) * 1000.0)
        viewer.tail = buffer[last:][-512:]


def run_client(port: int, count: int, first_index: int) -> None:
    """`count` viewers; prints "ready", reads "START END" from stdin, counts until END, prints JSON.
    One viewer in PROBE_EVERY is read the moment data arrives (epoll) and gives the latency figures; the
    others are swept every SWEEP_S (a few messages per read instead of one: the client stays cheaper than
    the broker), and once more at END, so whatever reached their sockets by END counts."""
    probes, bulk, failed = {}, [], 0
    for i in range(count):
        try:
            s, rest = open_viewer(port, first_index + i)
        except OSError:
            failed += 1
            continue
        viewer = ViewerCount()
        viewer.tail = rest
        if i % PROBE_EVERY == 0:
            probes[s.fileno()] = (s, viewer)
        else:
            bulk.append((s, viewer))
    print("ready", flush=True)
    start, end = (float(v) for v in sys.stdin.readline().split())
    poller = select.epoll()
    for fd in probes:
        poller.register(fd, select.EPOLLIN)
    latencies: list[float] = []
    next_sweep = time.time() + SWEEP_S
    while (now := time.time()) < end:
        for fd, _ in poller.poll(max(0.0, min(next_sweep, end) - now)):
            s, viewer = probes[fd]
            _read(s, viewer, start, end, latencies)
        if time.time() >= next_sweep:
            for s, viewer in bulk:
                _read(s, viewer, start, end, None)
            next_sweep += SWEEP_S
    for s, viewer in [*bulk, *probes.values()]:
        _read(s, viewer, start, end, None)
    everyone = [*probes.values(), *bulk]
    print(json.dumps({"received": [v.received for _, v in everyone], "failed": failed, "latency_ms": latencies}))
    for s, _ in everyone:
        s.close()


# --- one case --------------------------------------------------------------------------------------------

def run_case(viewers: int, duration_s: float = DURATION_S) -> dict[str, float]:
    with tempfile.TemporaryDirectory(prefix="bench-mqtt-") as tmp:
        workdir = Path(tmp)
        broker, tcp_port, ws_port = start_mosquitto(workdir)
        log = workdir / "published.json"
        gateway = subprocess.Popen([sys.executable, "-m", "benchmarks.bench_mqtt", "gateway", str(tcp_port), str(log)],
                                   cwd=ROOT, stdout=subprocess.PIPE, text=True)
        clients: list[subprocess.Popen] = []
        try:
            if gateway.stdout.readline().strip() != "ready":
                raise RuntimeError("the gateway runner did not start")
            per = [viewers // CLIENT_PROCESSES + (i < viewers % CLIENT_PROCESSES) for i in range(CLIENT_PROCESSES)]
            first = 0
            for k in per:
                if k:
                    clients.append(subprocess.Popen(
                        [sys.executable, "-m", "benchmarks.bench_mqtt", "client", str(ws_port), str(k), str(first)],
                        cwd=ROOT, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True))
                first += k
            start, end = open_window(clients, WARMUP_S, duration_s)  # each handshake has a 30 s socket timeout
            pids = {"broker": broker.pid, "gateway": gateway.pid}
            cpu0 = {name: proc_cpu_s(pid) for name, pid in pids.items()}
            clients0, busy0, t0 = sum(proc_cpu_s(c.pid) for c in clients), machine_busy_s(), time.monotonic()
            time.sleep(max(0.0, end - time.time()))
            elapsed = time.monotonic() - t0
            cpu = {name: (proc_cpu_s(pid) - cpu0[name]) / elapsed for name, pid in pids.items()}
            client_cpu = (sum(proc_cpu_s(c.pid) for c in clients) - clients0) / elapsed
            busy = (machine_busy_s() - busy0) / elapsed
            results = [json.loads(c.communicate(timeout=60)[0]) for c in clients]
        finally:
            for c in clients:
                if c.poll() is None:
                    c.kill()
            gateway.terminate()
            gateway.wait(15)
            broker.terminate()
            broker.wait(15)
        published = sum(1 for _, rx in json.loads(log.read_text()) if start <= rx <= end)
    counts = np.array([n for r in results for n in r["received"]], dtype=float)
    latencies = np.concatenate([r["latency_ms"] for r in results]) if results else np.array([])
    shares = counts / published if published else counts * 0
    return {
        "viewers": viewers, "rate_hz": RATE_HZ, "published": published,
        "worst_viewer_share": float(shares.min()) if len(shares) else 0.0,
        "median_viewer_share": float(np.median(shares)) if len(shares) else 0.0,
        "failed_viewers": sum(r["failed"] for r in results),
        "p50_ms": float(np.percentile(latencies, 50)) if len(latencies) else float("nan"),
        "p99_ms": float(np.percentile(latencies, 99)) if len(latencies) else float("nan"),
        "broker_cpu_pct": 100 * cpu["broker"], "gateway_cpu_pct": 100 * cpu["gateway"],
        "clients_cpu_pct": 100 * client_cpu,
        "other_load_cores": busy - cpu["broker"] - cpu["gateway"] - client_cpu,
    }


def run(cases=(500, 2000), runs: int = 3) -> list[dict[str, float]]:
    return [run_case(n) for n in cases for _ in range(runs)]


if __name__ == "__main__":
    if sys.argv[1:2] == ["gateway"]:
        run_gateway(int(sys.argv[2]), sys.argv[3])
    elif sys.argv[1:2] == ["client"]:
        run_client(int(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4]))
    else:
        for row in run(tuple(int(a) for a in sys.argv[1:]) or (500, 2000)):
            print(row)
