"""The gateway's side of the protocol v1 contract (protocol/v1/messages.schema.json).

Real clients record every message the gateway sends over whole runs (a simulator with every
control, a calibration session, a recording and its replay with the timeline, bad messages and
a flood; sharing with tokens and a viewer's refused control; a relay whose upstream goes away),
and each is validated against the schema entry its `type` names; so is every control message the
runs send. The schema's every entry (and each `oneOf` branch of one: the ack kinds) must have been
seen: an entry nothing emits, or a message nothing validates, fails. The example messages the
dashboard's tests use (protocol/v1/examples/) must be what the generator makes of the schema.
"""

from __future__ import annotations

import asyncio
import contextlib
import importlib.util
import json
from pathlib import Path

import jsonschema
import pytest
from websockets.asyncio.client import connect

from conftest import ROOT, timeout_s
from gateway.serve.access import AccessPolicy
from gateway.sources.firmware_sim import FirmwareSimSource
from gateway.sources.relay import RelaySource
from gateway.sources.simulated import SimulatorSource
from gateway_harness import running_gateway, samples_of, wait_until

_spec = importlib.util.spec_from_file_location("generate_examples", ROOT / "protocol" / "generate_examples.py")
generate_examples = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(generate_examples)

SCHEMA = generate_examples.load_schema()  # what the gateway sends
CONTROLS = generate_examples.load_schema(generate_examples.CONTROLS_PATH)  # what the operator sends
DEFS = SCHEMA["$defs"]
MESSAGE_TYPES = generate_examples.message_types(SCHEMA)
CONTROL_TYPES = generate_examples.message_types(CONTROLS)
SCHEMAS = {"to-viewer": SCHEMA, "to-gateway": CONTROLS}


def _validators(schema: dict) -> dict[str, jsonschema.Draft202012Validator]:
    return {name: jsonschema.Draft202012Validator({"$schema": schema["$schema"], "$defs": schema["$defs"],
                                                   "$ref": f"#/$defs/{name}"}) for name in schema["$defs"]}


VALIDATORS = {direction: _validators(schema) for direction, schema in SCHEMAS.items()}


class Contract:
    """Validates messages against the schema and remembers which entries (and branches) it saw."""

    def __init__(self) -> None:
        self.seen: set[str] = set()
        self.problems: list[str] = []
        self.count = 0

    def check(self, message, direction: str) -> None:
        """direction: "to-viewer" (the gateway sent it) or "to-gateway" (a control message)."""
        self.count += 1
        defs = SCHEMAS[direction]["$defs"]
        kind = message.get("type") if isinstance(message, dict) else None
        if not (isinstance(kind, str) and kind[:1].islower() and kind in defs):
            self.problems.append(f"{direction} message of no schema entry: {json.dumps(message)[:300]}")
            return
        validators = VALIDATORS[direction]
        errors = sorted(validators[kind].iter_errors(message), key=lambda e: list(e.absolute_path))
        if errors:
            self.problems.append(f"{kind}: {errors[0].message[:200]} at {list(errors[0].absolute_path)} "
                                 f"in {json.dumps(message)[:300]}")
            return
        prefix = "" if direction == "to-viewer" else "control:"
        self.seen.add(prefix + kind)
        for branch in defs[kind].get("oneOf", ()):
            name = branch["$ref"].rsplit("/", 1)[-1]
            if validators[name].is_valid(message):
                self.seen.add(f"{prefix}{kind}/{name}")

    def assert_clean(self) -> None:
        assert not self.problems, "\n".join(self.problems[:10])


SEEN: set[str] = set()  # over the whole module: every entry must turn up in some run
RUNS_DONE: set[str] = set()


class Viewer:
    """A real client that keeps (and validates) every message it gets, and sends validated controls."""

    def __init__(self, ws, contract: Contract) -> None:
        self.ws = ws
        self.contract = contract
        self.messages: list[dict] = []
        self._task = asyncio.get_running_loop().create_task(self._read())

    async def _read(self) -> None:
        with contextlib.suppress(Exception):
            async for text in self.ws:
                message = json.loads(text)
                self.contract.check(message, "to-viewer")
                self.messages.append(message)

    async def until(self, predicate, what: str, timeout: float = 10.0, start: int = 0) -> dict:
        found: list[dict] = []

        def done() -> bool:
            found[:] = [m for m in self.messages[start:] if predicate(m)][:1]
            return bool(found)

        await wait_until(done, timeout, what)
        return found[0]

    async def ask(self, request, timeout: float = 10.0) -> dict:
        """Sends a control message (validated as one unless it is meant to be bad); its answer. A run
        asks faster than the operator's 5 a second at times (a step that finishes at once): a
        `rate-limited` answer is sent again once the limiter has room (it refills 5 a second)."""
        if isinstance(request, dict):
            self.contract.check(request, "to-gateway")
        for _ in range(10):
            start = len(self.messages)
            await self.ws.send(json.dumps(request) if isinstance(request, dict) else request)
            reply = await self.until(lambda m: m["type"] in ("ack", "error"), f"the answer to {request!r}", timeout, start)
            if reply.get("error") != "rate-limited":
                return reply
            await asyncio.sleep(0.25)  # (one token's time: the limiter's own refill rate)
        return reply

    async def close(self) -> None:
        await self.ws.close()
        self._task.cancel()
        with contextlib.suppress(asyncio.CancelledError):
            await self._task


@contextlib.asynccontextmanager
async def viewer(url: str, contract: Contract):
    async with connect(url, open_timeout=timeout_s(5)) as ws:
        client = Viewer(ws, contract)
        try:
            await client.until(lambda m: m["type"] == "history", "hello and history")
            yield client
        finally:
            await client.close()


def of_type(kind: str, **fields):
    return lambda m: m["type"] == kind and all(m.get(k) == v for k, v in fields.items())


def finish(contract: Contract, run: str) -> None:
    contract.assert_clean()
    assert contract.count > 0
    SEEN.update(contract.seen)
    RUNS_DONE.add(run)


# -- the runs ------------------------------------------------------------------------------------

async def run_controls(tmp_path: Path) -> Contract:
    """One operator drives everything a live stream offers, beside a `?fields=q` and a `?rate=` viewer."""
    contract = Contract()
    source = SimulatorSource("rest", 200.0)  # above 100 Hz: batched `samples`
    async with running_gateway(source, calibration_dir=tmp_path / "calibration",
                               recordings_dir=tmp_path / "recordings") as gw:
        gw.hub.taps.append(lambda message: contract.check(message, "to-viewer"))  # what MQTT / Foxglove get too
        async with viewer(gw.url, contract) as op, viewer(f"{gw.url}?fields=q", contract) as compact, \
                viewer(f"{gw.url}?rate=10", contract) as slow:
            await op.until(of_type("samples"), "a batch of samples")
            await op.until(of_type("stats"), "stats")
            for request in ({"type": "tare"}, {"type": "untare"}, {"type": "set_filter", "name": "vqf"},
                            {"type": "compare", "name": "complementary"}):
                assert (await op.ask(request))["type"] == "ack", request
            await op.until(lambda m: any("q2" in s for s in samples_of(m)), "a compared sample")
            await compact.until(lambda m: any("q2" in s for s in samples_of(m)), "a compact compared sample")
            assert (await op.ask({"type": "compare", "name": None}))["type"] == "ack"
            for bad, code in (("{", "bad-json"), ("[1]", "bad-message"), (b"\x00", "bad-message"),
                              (json.dumps({"type": "nope"}), "unknown-type"),
                              (json.dumps({"type": "set_filter", "name": "nope"}), "bad-value")):
                assert (await op.ask(bad))["error"] == code, bad

            # a calibration session: gyro to the end and saved, a magnetometer sweep cut short
            assert (await op.ask({"type": "calibrate", "action": "start", "step": "gyro"}))["type"] == "ack"
            await op.until(of_type("calibration", state="done"), "the gyro step done", timeout=15)
            assert (await op.ask({"type": "calibrate", "action": "save"}))["type"] == "ack"
            await op.until(lambda m: m["type"] == "config" and m["calibration"] is not None, "the new calibration")
            assert (await op.ask({"type": "calibrate", "action": "start", "step": "mag"}))["type"] == "ack"
            await op.until(lambda m: m["type"] == "calibration" and "points" in m, "the sweep's points")
            assert (await op.ask({"type": "calibrate", "action": "finish"}))["type"] in ("ack", "error")
            assert (await op.ask({"type": "calibrate", "action": "cancel"}))["type"] == "ack"

            # a recording, then its replay under the timeline's control, then live again
            started = await op.ask({"type": "record", "action": "start", "format": "csv"})
            assert started["type"] == "ack", started
            await op.until(lambda m: m["type"] == "recording" and m["state"] == "running" and m["rows"] > 150,
                           "rows recorded")
            assert (await op.ask({"type": "marker", "name": "a marker"}))["type"] == "ack"
            stopped = await op.ask({"type": "record", "action": "stop"})
            assert stopped["type"] == "ack", stopped
            assert (await op.ask({"type": "replay", "name": started["name"]}))["type"] == "ack"
            await op.until(of_type("source"), "the source swapped")
            await op.until(lambda m: m["type"] == "markers" and len(m["markers"]) == 1, "the recording's markers")
            loaded = await op.until(lambda m: m["type"] == "timeline" and m["end_s"] is not None, "the loaded timeline")
            middle = (loaded["start_s"] + loaded["end_s"]) / 2
            for request in ({"action": "pause"}, {"action": "step"}, {"action": "speed", "speed": 2.0},
                            {"action": "loop", "loop": True}, {"action": "seek", "t_s": middle}, {"action": "play"}):
                reply = await op.ask({"type": "replay_control", **request})
                assert reply["type"] == "ack", (request, reply)
            await op.until(of_type("replay_curves"), "the whole recording's curves", timeout=20)
            assert (await op.ask({"type": "live"}))["type"] == "ack"
            await op.until(lambda m: m["type"] == "source" and m["source"]["kind"] == "sim", "live again")

            # a flood: refused, not answered with anything the schema does not know
            for _ in range(14):
                await op.ws.send(json.dumps({"type": "tare"}))
            await op.until(lambda m: m["type"] == "error" and m["error"] == "rate-limited", "rate-limited")
            await slow.until(lambda m: bool(samples_of(m)), "a decimated sample")
    return contract


async def run_sharing(tmp_path: Path) -> Contract:
    """Shared: the operator and a viewer by token; the viewer's control is refused, its token rotated."""
    contract = Contract()
    access = AccessPolicy(share=True)
    async with running_gateway(SimulatorSource("motion", 50.0), access=access,
                               recordings_dir=tmp_path / "shared-recordings") as gw:
        async with viewer(f"{gw.url}?token={access.operator_token}", contract) as op, \
                viewer(f"{gw.url}?token={access.viewer_token}", contract) as guest:
            refused = await guest.ask({"type": "tare"})
            assert refused["error"] == "forbidden"
            assert (await op.ask({"type": "record", "action": "start", "format": "mcap"}))["type"] == "ack"
            assert await guest.until(of_type("recording", state="running"), "the viewer's recording state") == \
                {"type": "recording", "state": "running"}
            assert (await op.ask({"type": "record", "action": "stop"}))["type"] == "ack"
            await guest.until(of_type("recording", state="stopped"), "stopped, for the viewer")
            assert (await op.ask({"type": "rotate_viewer_token"}))["type"] == "ack"
            await wait_until(lambda: guest.ws.close_code is not None, what="the old token's viewer cut")
    return contract


async def run_relay(tmp_path: Path) -> Contract:
    """A relay of another gateway: what its viewers get, also when the upstream goes away."""
    contract = Contract()
    upstream_cm = running_gateway(SimulatorSource("motion", 100.0))
    upstream = await upstream_cm.__aenter__()
    try:
        async with running_gateway(RelaySource(upstream.url)) as relay, viewer(relay.url, contract) as client:
            await client.until(lambda m: bool(samples_of(m)), "relayed samples")
            await client.until(lambda m: m["type"] == "stats" and m["link"].get("format") == "relay", "relay stats")
            await upstream_cm.__aexit__(None, None, None)
            upstream_cm = None
            await client.until(of_type("status", state="lost"), "the upstream lost")
    finally:
        if upstream_cm is not None:
            await upstream_cm.__aexit__(None, None, None)
    return contract


async def run_firmware(tmp_path: Path) -> Contract:
    """The real firmware in simavr behind a pty: its format announced, its board configured."""
    contract = Contract()
    source = FirmwareSimSource("rest")
    async with running_gateway(source) as gw:
        await wait_until(lambda: source.device_info() is not None, timeout=30, what="the board's INFO")
        async with viewer(gw.url, contract) as op:
            await op.until(lambda m: bool(samples_of(m)), "samples from the firmware", timeout=20)
            reply = await op.ask({"type": "device", "action": "set", "rate_hz": 50}, timeout=20)
            assert reply["type"] == "ack", reply
            await op.until(of_type("device", ok=True), "the device broadcast")
            await op.until(lambda m: m["type"] == "config" and (m["device"] or {}).get("info", {}).get("rate_hz") == 50,
                           "the config with the new rate")
    return contract


async def run_fused_firmware(tmp_path: Path) -> Contract:
    """The thesis-style firmware (fused `w x y z` lines): its format, learned from the first bytes,
    is announced in a `config` with no filter."""
    contract = Contract()
    async with running_gateway(FirmwareSimSource("rest", ("legacy",))) as gw, viewer(gw.url, contract) as client:
        # (a viewer that came after the first bytes learns it from its hello)
        await client.until(lambda m: m["type"] in ("config", "hello") and m["filter"] is None,
                           "the fused format announced", timeout=20)
        sample = await client.until(lambda m: bool(samples_of(m)), "fused samples", timeout=20)
        assert samples_of(sample)[0]["health"] is None
    return contract


async def run_noise_settings(tmp_path: Path) -> Contract:
    """A device's noise settings: shown in hello and config, undone by the operator (then none)."""
    import os
    from gateway.calibration import noise_settings
    contract = Contract()
    directory = tmp_path / "calibration"
    noise_settings.save({"version": 1, "device": "sim", "created_unix_s": 1766590000.0, "recording": "still.csv",
                         "duration_s": 600.0, "rate_hz": 200.0, "figures": {}, "defaults": {},
                         "parameters": {"vqf.rest_th_gyro_dps": 0.6, "complementary.gain_per_s": 0.7}}, directory)
    old = os.environ.get("IMUSCOPE_CONFIG_DIR")
    os.environ["IMUSCOPE_CONFIG_DIR"] = str(tmp_path)  # where the undo sets the file aside
    try:
        async with running_gateway(SimulatorSource("rest", 50.0),
                                   noise_settings=noise_settings.load("sim", directory)) as gw, \
                viewer(gw.url, contract) as op:
            assert op.messages[0]["noise_settings"]["applied"]["complementary.gain_per_s"] == 0.7
            assert (await op.ask({"type": "noise_settings", "action": "undo"}))["type"] == "ack"
            await op.until(lambda m: m["type"] == "config" and m["noise_settings"] is None, "the defaults again")
    finally:
        if old is None:
            os.environ.pop("IMUSCOPE_CONFIG_DIR", None)
        else:
            os.environ["IMUSCOPE_CONFIG_DIR"] = old
    return contract


RUNS = {"controls": run_controls, "noise-settings": run_noise_settings, "sharing": run_sharing, "relay": run_relay, "firmware": run_firmware,
        "fused-firmware": run_fused_firmware}


FIRMWARE_RUNS = {"firmware", "fused-firmware"}  # the real firmware in simavr: `external`


def _marked(run: str):
    marks = [pytest.mark.external] if run in FIRMWARE_RUNS else []
    return pytest.param(run, marks=marks + [pytest.mark.slow] if run == "controls" else marks)


@pytest.mark.parametrize("run", [_marked(run) for run in RUNS])
async def test_every_message_of_a_run_matches_the_schema(run, tmp_path):
    contract = await RUNS[run](tmp_path)
    finish(contract, run)


@pytest.mark.external  # it does the runs not done yet, the firmware's among them
@pytest.mark.slow
async def test_every_schema_entry_is_seen_in_the_runs(tmp_path):
    for run, scenario in RUNS.items():  # the runs this session did not do yet (a -k selection)
        if run not in RUNS_DONE:
            finish(await scenario(tmp_path / run), run)
    expected = set(MESSAGE_TYPES) | {f"control:{name}" for name in CONTROL_TYPES}
    for name in MESSAGE_TYPES:
        expected.update(f"{name}/{b['$ref'].rsplit('/', 1)[-1]}" for b in DEFS[name].get("oneOf", ()))
    missing = sorted(expected - SEEN)
    assert not missing, f"schema entries no run sent or validated: {', '.join(missing)}"


# -- the schema itself and the examples ------------------------------------------------------------

def test_the_schemas_are_valid_json_schema_and_name_each_message_by_its_type():
    for schema in SCHEMAS.values():
        jsonschema.Draft202012Validator.check_schema(schema)
        assert schema["x-protocol-version"] == 1
        defs = schema["$defs"]
        for name in generate_examples.message_types(schema):
            branches = [defs[b["$ref"].rsplit("/", 1)[-1]] for b in defs[name]["oneOf"]] if "oneOf" in defs[name] \
                else [defs[name]]
            for b in branches:
                assert b["properties"]["type"] == {"const": name} and "type" in b["required"], name
                assert b.get("additionalProperties") is False, f"{name}: the shape is closed"


def test_the_checked_in_examples_are_the_generators_and_match_the_schema():
    expected = generate_examples.generated_files(SCHEMA)
    on_disk = {p.name: p.read_text(encoding="utf-8") for p in generate_examples.EXAMPLES_DIR.glob("*.json")}
    assert sorted(on_disk) == sorted(expected), "run: python protocol/generate_examples.py"
    for name, text in expected.items():
        assert on_disk[name] == text, f"{name} is stale: run python protocol/generate_examples.py"
        for example in json.loads(text):
            kind = example["message"]["type"]
            errors = list(VALIDATORS["to-viewer"][example.get("branch", kind)].iter_errors(example["message"]))
            assert not errors, (name, example["case"], errors[0].message)


def test_the_dashboards_copy_of_the_rules_is_the_generators():
    on_disk = generate_examples.WEB_SCHEMA_PATH.read_text(encoding="utf-8")
    assert on_disk == generate_examples.web_schema_module(SCHEMA), "web/src/wire-schema.js is stale: run python protocol/generate_examples.py"


def test_a_message_off_the_schema_is_caught():
    """The checker itself: an unknown field, a missing one, a wrong unit, an unknown type all fail."""
    sample = json.loads((generate_examples.EXAMPLES_DIR / "sample.json").read_text())[0]["message"]
    for bad in ({**sample, "radius": 1.0}, {k: v for k, v in sample.items() if k != "seq"},
                {**sample, "q": [1, 0, 0, 0]}, {"type": "calibration_cloud"}, {**sample, "type": "tare"}):
        contract = Contract()
        contract.check(bad, "to-viewer")
        assert contract.problems and not contract.seen, bad
