"""The dashboard benchmark's harness: a headless Chromium with nothing attached, the page measuring
itself (?benchmark=S) at the size asked for, its 3D view drawn in the render worker; and the printed
budget names each part."""

import pytest

from benchmarks import bench_dashboard

pytestmark = pytest.mark.browser


def test_a_short_run_measures_the_page_at_1280x800_with_the_3d_view_in_its_worker():
    row = bench_dashboard.measure(100.0, "motion", seconds=2)
    assert row["render"] == "worker"
    assert 5 < row["fps_mean"] <= 61 and row["fps_worst_second"] > 0  # (the figure itself is the benchmark's)
    assert row["view_3d_fps"] > 0  # the worker drew pictures while the board turned
    assert row["received"] > 150 and row["dropped"] == 0
    assert row["chart_quat_ms"] > 0 and row["messages_ms"] > 0  # the page's own profile ran
    lines = bench_dashboard.budget_lines(row)
    assert lines[0].startswith("motion @ 100 Hz, 3D drawn in the render worker: ")
    assert any(line.strip().startswith("chart accel") for line in lines)
    assert "load average" in lines[0]


def test_the_anchor_draws_in_the_page():
    row = bench_dashboard.measure(100.0, "motion", seconds=2, render="page")
    assert row["render"] == "page" and row["view_3d_fps"] > 0
    assert "worker / page (same run)" in bench_dashboard.ratio_line(row, row)


def test_a_page_that_never_reports_is_an_error_not_a_hang():
    with pytest.raises(RuntimeError, match="printed no benchmark line"):
        bench_dashboard._page_budget("data:text/html,<p>no dashboard here</p>", seconds=0.01, wait_s=3)
