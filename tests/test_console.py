"""What the gateway prints for the person at the console: how to stop it, links others can open
(this machine's IP addresses and its name), the side-by-side URL of several streams, and the
simulator's scenarios in --help."""

import asyncio
import re
import socket
import subprocess
import sys
import urllib.request

from conftest import ROOT, timeout_s
from gateway_harness import status_of

from gateway.serve.host_addresses import link_hosts, reachable_addresses
from gateway.sources.simulator import SCENARIOS


def test_help_lists_every_simulator_scenario_from_the_registry():
    out = subprocess.run([sys.executable, "-m", "gateway", "--help"], cwd=ROOT, capture_output=True, text=True,
                         timeout=timeout_s(30)).stdout
    line = next(ln for ln in out.splitlines() if "simulator scenarios" in ln)
    listed = [w.split()[0] for w in line.split(": ", 1)[1].split(", ")]
    assert listed == list(SCENARIOS)
    assert "motion (default)" in line


def test_the_console_says_how_to_stop_it(gateway_process):
    g = gateway_process("--source", "sim")
    line = g.wait_for_line("Ctrl-C")
    assert line == "imuscope: running; Ctrl-C to stop"
    # it comes after the dashboard's URL: the last thing printed at start
    assert g.lines.index(line) > next(i for i, ln in enumerate(g.lines) if "dashboard at" in ln)


def test_share_links_name_each_ip_address_and_the_host_name_and_each_one_works(gateway_process):
    g = gateway_process("--source", "sim", "--share")  # all interfaces
    g.wait_for_line("Ctrl-C")
    text = "\n".join(g.lines)
    viewer = re.findall(r"viewer link \(read-only\): (\S+)", text)
    block = text.split("viewer link", 1)[1].split("operator link", 1)[0]
    links = viewer + re.findall(r"imuscope:   or (\S+)", block)
    addresses = reachable_addresses(ipv6=False)
    assert addresses, "this machine has no non-loopback IPv4 address to test with"
    hosts = [urllib.request.urlparse(u).hostname for u in links]
    assert hosts == addresses + [socket.gethostname()]
    assert all("127.0.0.1" not in u and "0.0.0.0" not in u for u in links)
    tokens = {u.rsplit("token=", 1)[1] for u in links}
    assert len(tokens) == 1
    operator = re.findall(r"operator link [^:]*: (\S+)", text)
    assert len(operator) == 1 and operator[0].rsplit("token=", 1)[1] not in tokens
    # each address link reaches this gateway as a viewer (the Host check accepts it)
    port = urllib.request.urlparse(links[0]).port
    token = tokens.pop()
    for address in addresses:
        hello = asyncio.run(status_of(f"ws://{address}:{port}/ws?token={token}"))
        assert isinstance(hello, dict) and hello["role"] == "viewer", hello


def test_links_for_one_bound_address_name_that_address_only():
    assert link_hosts("192.0.2.7") == ["192.0.2.7"]
    assert link_hosts("fd00::5") == ["[fd00::5]"]
    wildcard = link_hosts("0.0.0.0")
    assert wildcard[-1] == socket.gethostname() and all(":" not in h for h in wildcard)


def test_several_streams_print_the_side_by_side_url_with_the_streams_filled_in(gateway_process):
    g = gateway_process("--source", "a=sim:rest", "--source", "b=sim")
    line = g.wait_for_line("side by side")
    url = re.search(r"side by side: (\S+)", line).group(1)
    assert url.endswith("/side-by-side.html?streams=a,b")
    page = urllib.request.urlopen(url, timeout=timeout_s(10)).read().decode()
    assert "side-by-side.js" in page


def test_shared_several_streams_print_a_side_by_side_link_others_can_open(gateway_process):
    # before: http://0.0.0.0:PORT/side-by-side.html?streams=a,b, no token: nobody else could open it
    g = gateway_process("--source", "a=sim:rest", "--source", "b=sim", "--share")
    g.wait_for_line("Ctrl-C")
    text = "\n".join(g.lines)
    viewer_token = re.search(r"viewer link \(read-only\): \S+token=(\S+)", text).group(1)
    url = re.search(r"side by side: (\S+)", text).group(1)
    parts = urllib.request.urlparse(url)
    assert parts.hostname == reachable_addresses(ipv6=False)[0]
    assert parts.query == f"streams=a,b&token={viewer_token}"
    page = urllib.request.urlopen(url, timeout=timeout_s(10)).read().decode()
    assert "side-by-side.js" in page
    for name in ("a", "b"):  # the page's WebSockets, with its token, are viewers of each stream
        hello = asyncio.run(status_of(f"ws://{parts.hostname}:{parts.port}/ws?token={viewer_token}&stream={name}"))
        assert isinstance(hello, dict) and hello["role"] == "viewer", hello
