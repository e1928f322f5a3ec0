"""`make bench` / `python -m benchmarks`: prints every benchmark's figures.

    python -m benchmarks [gateway|decoder|serial|simulator|offline|export|mcap-read|seek|replay-switch|fanout|mqtt|dashboard|view-drag|first-picture|firmware|noise|gain|accuracy] ...
                                                    (default: all but gain and accuracy)
The gain sweep (`gain`) runs the complementary filter over BROAD and the simulator for several
gains; it takes several minutes.
    python -m benchmarks broad-firmware [--trials 01,06] [--seconds S] ...   BROAD through the firmware
                                                    in simavr and the gateway (bench_broad_firmware.py)
"""

from __future__ import annotations

import sys


def _print_table(title: str, rows) -> None:
    print(f"\n== {title}")
    if isinstance(rows, dict):
        for k, v in rows.items():
            print(f"  {k:48s} {v:14,.1f}" if isinstance(v, float) else f"  {k:48s} {v:>14}")
    else:
        for row in rows:
            print("  " + "  ".join(f"{k}={v:.3g}" if isinstance(v, float) else f"{k}={v}" for k, v in row.items()))


def main(names: list[str]) -> None:
    if names[:1] == ["broad-firmware"]:  # it takes options of its own
        from benchmarks import bench_broad_firmware
        sys.exit(bench_broad_firmware.main(names[1:]))
    names = names or ["gateway", "decoder", "serial", "simulator", "offline", "export", "seek", "fanout", "mqtt", "dashboard", "firmware"]
    for name in names:
        if name == "gateway":
            from benchmarks import bench_gateway
            _print_table("gateway throughput (400 Hz bumps scenario, one core)", bench_gateway.run())
        elif name == "decoder":
            from benchmarks import bench_decoder
            _print_table("protocol v1 decoder", bench_decoder.run())
        elif name == "serial":
            from benchmarks import bench_serial
            _print_table("serial link recovery after a replug (pty)", bench_serial.run())
        elif name == "firmware":
            from benchmarks import bench_firmware
            for line in bench_firmware.sizes():
                print("  " + line)
            _print_table("firmware in simavr (simulated time)", bench_firmware.run())
        elif name == "simulator":
            from benchmarks import bench_simulator
            _print_table("simulator speed (1 h at 400 Hz)", bench_simulator.run())
        elif name == "fanout":
            from benchmarks import bench_fanout
            _print_table("fan-out (viewers in 2 client processes, 10 s, latency from rx after 2 s of warm-up)", bench_fanout.run())
        elif name == "mqtt":
            from benchmarks import bench_mqtt
            _print_table("through Mosquitto (MQTT-over-WebSocket viewers of the 30 Hz compact topic in 4 client "
                         "processes, 10 s, worst viewer's share)", bench_mqtt.run())
        elif name == "dashboard":
            from benchmarks import bench_dashboard
            _print_table("dashboard fps in headless Chromium", bench_dashboard.run())
        elif name == "view-drag":
            from benchmarks import bench_view_drag
            _print_table("3D view under a drag in headless Chromium (sim@100)", bench_view_drag.run())
        elif name == "first-picture":
            from benchmarks import bench_first_picture
            _print_table("first picture after opening, headless Chromium (sim@100, 5 fresh profiles per mode)",
                         bench_first_picture.run())
        elif name == "offline":
            from benchmarks import bench_offline
            _print_table("gateway filter on 1 h at 400 Hz (CSV and MCAP; anchor: the batch update on the arrays)",
                         bench_offline.run())
        elif name == "seek":
            from benchmarks import bench_seek
            _print_table("replay seek on 1 h at 400 Hz (the seek handler's work)", bench_seek.run())
        elif name == "replay-switch":
            from benchmarks import bench_replay_switch
            bench_replay_switch.main([])
        elif name == "mcap-read":
            from benchmarks import bench_mcap_read
            _print_table("MCAP read side on 1 h at 400 Hz (filter and export to CSV, read_imu; anchor: the vqf batch "
                         "update on the arrays)", bench_mcap_read.run())
        elif name == "export":
            from benchmarks import bench_export
            _print_table("gateway export CSV <-> MCAP on 1 h at 400 Hz (a child process per direction; anchor: "
                         "foxglove-sdk writing the same messages pre-encoded, in this process)", bench_export.run())
        elif name == "noise":
            from benchmarks import bench_noise
            _print_table("noise report on the still scenario (1 h at 400 Hz): recovered vs injected, speed",
                         bench_noise.run())
        elif name == "accuracy":
            from benchmarks import accuracy
            accuracy.main([])
        elif name == "gain":
            from benchmarks import gain_sweep
            _print_table("complementary gain sweep (inclination RMSE, deg)", gain_sweep.run())
        else:
            sys.exit(f"python -m benchmarks: unknown benchmark {name!r}")


if __name__ == "__main__":
    from benchmarks.broad_data import BroadDataMissing
    try:
        main(sys.argv[1:])
    except BroadDataMissing as exc:
        sys.exit(f"python -m benchmarks: {exc}")
