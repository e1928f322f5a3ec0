"""The board's configuration as viewers see it and the operator changes it: the `device` summary in
hello/config, and the `device` control (`DeviceControl(stream)`, a stream feature).

- `device_summary`: null for a source without a board (or one speaking the thesis / legacy lines);
  else the baud, the link budget, the allowed values (`gateway/device/settings.py`) and the board's
  last INFO.
- The `device` control (the operator's):
  `{"type":"device","action":"set","rate_hz":N,"accel_fs_g":G,"gyro_fs_dps":D,"mag_fs_gauss":X}`
  (any subset) or `{"type":"device","action":"start"|"stop"}`, checked here and handed to the
  source's `device_link` (`gateway/device/link.py`); answered with
  `{"type":"ack","request":"device","action":..,"results":[..],"device":{..}}` or an error
  (`bad-value`, or `device` when the board refused, did not answer, or the source has no board);
  every viewer gets `{"type":"device","action":..,"ok":..,"results":[..],"detail":..,"device":{..}}`
  and a `config` whose `device` is the re-read INFO.
"""

from __future__ import annotations

import asyncio
from typing import Any

from ..serve import wire
from ..decoders.detect import PROTOCOL_V1
from ..stream_feature import StreamFeature
from .link import DeviceLink
from .settings import (ACCEL_FS_G, GYRO_FS_DPS, LINK_SHARE, MAG_FS_GAUSS, RATE_CHOICES_HZ, DeviceConfigError,
                              Wanted, budget_refusal, check_accel_fs, check_gyro_fs, check_mag_fs, check_rate,
                              link_use, max_rate_hz)

JOB_TIMEOUT_S = 10.0  # what the control waits for a whole job at most


# ---------------------------------------------------------------- what viewers see

def device_summary(source) -> dict[str, Any] | None:
    """The board's configuration for hello/config: None for a source without a board."""
    if source.device_link is None or source.detected_format not in (None, PROTOCOL_V1):  # the thesis / legacy lines: nothing to set
        return None
    info = source.device_info()
    baud = info.baud if info is not None and info.baud else source.baud
    summary: dict[str, Any] = {
        "configurable": True, "baud": baud, "link_share_max": LINK_SHARE, "max_rate_hz": max_rate_hz(baud),
        "choices": {"rate_hz": [r for r in RATE_CHOICES_HZ], "accel_fs_g": list(ACCEL_FS_G),
                    "gyro_fs_dps": list(GYRO_FS_DPS), "mag_fs_gauss": list(MAG_FS_GAUSS)},
        "info": None,
    }
    if info is not None:
        summary["info"] = {
            "firmware": ".".join(map(str, info.fw_version)), "streaming": bool(info.streaming),
            "rate_hz": info.sample_rate_hz, "link_use": round(link_use(info.sample_rate_hz, baud), 4),
            "accel": {"addr": info.accel.addr, "id": info.accel.id, "fs_g": info.accel.fs_g,
                      "odr_hz": info.accel.odr_hz} if info.has_accel else None,
            "gyro": {"addr": info.gyro.addr, "whoami": info.gyro.whoami, "fs_dps": info.gyro.fs_dps,
                     "odr_hz": info.gyro.odr_hz} if info.has_gyro else None,
            "mag": {"addr": info.mag.addr, "id": info.mag.id, "fs_gauss": info.mag.fs_mgauss / 1000,
                    "odr_hz": info.mag.odr_chz / 100} if info.has_mag else None,
        }
    return summary


# ---------------------------------------------------------------- the operator's control

ACTIONS = ("set", "start", "stop")
SET_FIELDS = {"rate_hz": ("rate_hz", check_rate), "accel_fs_g": ("accel_fs_g", check_accel_fs),
              "gyro_fs_dps": ("gyro_fs_dps", check_gyro_fs), "mag_fs_gauss": ("mag_fs_mgauss", check_mag_fs)}


def parse_request(request: dict[str, Any], source) -> Wanted | dict[str, Any]:
    """The Wanted of a `device` message, or the error to answer."""
    action = request.get("action")
    if action not in ACTIONS:
        return wire.error("bad-value", f'"action" must be one of {", ".join(ACTIONS)}')
    if action != "set":
        return Wanted(streaming=action == "start")
    values = {}
    for key, (item, check) in SET_FIELDS.items():
        if key not in request:
            continue
        value = request[key]
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            return wire.error("bad-value", f'"{key}" must be a number')
        try:
            values[item] = check(value)
        except DeviceConfigError as exc:
            return wire.error("bad-value", str(exc))
    if not values:
        return wire.error("bad-value", f'"set" needs at least one of {", ".join(SET_FIELDS)}')
    if "rate_hz" in values:
        info = source.device_info()
        baud = info.baud if info is not None and info.baud else source.baud
        refusal = budget_refusal(values["rate_hz"], baud)
        if refusal is not None:
            return wire.error("bad-value", refusal)
    return Wanted(**values)


class DeviceControl(StreamFeature):
    """The `device` control of one stream. (The config viewers get also follows the board's INFO
    without a request: the serial source reports every new INFO as a status, and the gateway sends a
    config with each status of a source that has a board.)"""

    name = "device"

    def __init__(self, gateway) -> None:
        self.gateway = gateway

    def controls(self):
        return {"device": self.handle}

    def handle(self, request: dict[str, Any]):
        source = self.gateway.source
        link = source.device_link
        if link is None:
            return wire.error("device", f"the source {source.kind!r} has no board to configure "
                                    "(serial and firmware-sim sources do)")
        if source.device_info() is None:
            return wire.error("device", "the board has not sent its INFO yet (not protocol v1, or not connected)")
        parsed = parse_request(request, source)
        if isinstance(parsed, dict):
            return parsed
        return self._run(request["action"], link, parsed)

    async def _run(self, action: str, link: DeviceLink, wanted: Wanted) -> dict[str, Any]:
        future = link.want(wanted)
        try:
            outcome = await asyncio.wait_for(asyncio.wrap_future(future), JOB_TIMEOUT_S)
        except asyncio.TimeoutError:
            detail = f"the board did not answer within {JOB_TIMEOUT_S:g} s (is the port still there?)"
            self.gateway.hub.publish(wire.device(action=action, ok=False, results=[], detail=detail,
                                                 device=device_summary(self.gateway.source)))
            return wire.error("device", detail)
        summary = device_summary(self.gateway.source)
        detail = "; ".join(r["detail"] for r in outcome["results"]) or action
        self.gateway.hub.publish(wire.device(action=action, ok=outcome["ok"], results=outcome["results"],
                                             detail=detail, device=summary))
        self.gateway.publish_config()
        if not outcome["ok"]:
            return wire.error("device", detail)
        return wire.ack("device", action=action, results=outcome["results"], device=summary,
                        from_seq=self.gateway.pipeline.next_seq)

