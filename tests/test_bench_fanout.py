"""The fan-out benchmark's delivered share sees a viewer that is behind (the harness is checked too)."""

from benchmarks.bench_fanout import delivered_shares


def viewer(first_seq, last_seq, rate_hz=100.0, start=1000.0):
    return {"received": last_seq - first_seq + 1, "oldest_seq": first_seq, "oldest_rx": start + first_seq / rate_hz,
            "newest_seq": last_seq, "newest_rx": start + last_seq / rate_hz}


def test_a_viewer_seconds_behind_has_a_low_share_and_the_others_a_whole_one():
    start, end = 1000.0, 1010.0  # 10 s at 100 Hz: seq 0..1000 published in the window
    on_time = viewer(0, 1000)
    behind = viewer(0, 700)  # 3 s behind at the end instant
    shares = delivered_shares([on_time, behind], 100.0, start, end)
    assert shares[0] == 1.0 and 0.69 < shares[1] < 0.71


def test_when_every_viewer_is_behind_the_window_edges_still_count():
    shares = delivered_shares([viewer(0, 500), viewer(0, 500)], 100.0, 1000.0, 1010.0)
    assert all(0.49 < s < 0.52 for s in shares)
