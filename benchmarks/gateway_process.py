"""A gateway started for a benchmark: `python -m gateway ARGS --port 0` from a tree (this checkout, or another
one given as `--baseline-tree`), its console drained so it never blocks on a full pipe."""

from __future__ import annotations

import os
import subprocess
import sys
import threading
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def start_gateway(args: list[str], tree: Path = ROOT) -> tuple[subprocess.Popen, str]:
    """The process and its http://HOST:PORT, once its console says where the dashboard is."""
    proc = subprocess.Popen([sys.executable, "-m", "gateway", *args, "--port", "0"],
                            cwd=tree, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            env={**os.environ, "PYTHONPATH": str(tree)})
    for line in proc.stdout:
        if "dashboard at " in line:
            url = line.split("dashboard at ", 1)[1].split()[0].rstrip("/")
            break
    else:
        raise RuntimeError("the gateway did not start")
    threading.Thread(target=lambda: [None for _ in proc.stdout], daemon=True).start()
    return proc, url
