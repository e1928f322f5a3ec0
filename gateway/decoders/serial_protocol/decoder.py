"""bytes -> ImuSample: the frame decoder and the SI converter together, GET_INFO requested when needed."""

from __future__ import annotations

from ...sample import ImuSample
from .encode import encode_get_info
from .frame_decoder import FrameDecoder
from .frames import InfoFrame
from .si_converter import SampleConverter


class SerialProtocolDecoder:
    """bytes -> ImuSample for the serial protocol: FrameDecoder + SampleConverter. Never raises in feed.

    While no INFO has arrived, SAMPLEs are dropped and a GET_INFO is queued (on the first such
    sample, then every INFO_RETRY_SAMPLES more); the I/O layer writes `data_to_send()` to the port.
    """

    INFO_RETRY_SAMPLES = 100  # 0.5 s at the default 200 Hz

    def __init__(self) -> None:
        self.frames = FrameDecoder()
        self.converter = SampleConverter()
        self._outgoing = bytearray()
        self.info_requests = 0

    @property
    def info(self) -> InfoFrame | None:
        return self.converter.info

    def feed(self, data: bytes) -> list[ImuSample]:
        frames = self.frames.feed(data)
        before = self.converter.samples_without_info
        out = self.converter.process(frames)
        after = self.converter.samples_without_info
        if after > before and (before == 0 or before // self.INFO_RETRY_SAMPLES != after // self.INFO_RETRY_SAMPLES):
            self.request_info()
        return out

    def request_info(self) -> None:
        self._outgoing += encode_get_info()
        self.info_requests += 1

    def data_to_send(self) -> bytes:
        """Bytes the decoder wants written to the device (GET_INFO requests); clears the queue."""
        data = bytes(self._outgoing)
        self._outgoing.clear()
        return data

    def stats(self) -> dict[str, int]:
        return self.frames.stats() | self.converter.stats() | {"info_requests": self.info_requests}
