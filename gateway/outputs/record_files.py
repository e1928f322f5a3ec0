"""`--record FILE` and `--record-raw FILE` as stream features: the files are created once the port
is bound (a gateway that fails on a busy port leaves no file behind to block the retry) and closed
when the stream stops, every row or byte written so far kept."""

from __future__ import annotations

from pathlib import Path

from ..errors import RuntimeFailure
from ..stream_feature import StreamFeature
from .csv_recording import RecordingError
from .markers import MarkedRecorder


class RecordFile(StreamFeature):
    """Every sample of the stream to FILE: MCAP for a .mcap name, else recording CSV v1."""

    name = "record_file"

    def __init__(self, stream, path: Path, overwrite: bool = False) -> None:
        self.stream, self.path, self.overwrite = stream, Path(path), overwrite
        self.recorder = None

    def open(self) -> None:
        from .mcap_recording import open_recorder
        try:
            self.recorder = MarkedRecorder(open_recorder(self.path, self.overwrite, pipeline=self.stream.pipeline,
                                                         source=self.stream.source.describe()))
        except RecordingError as exc:
            raise RuntimeFailure(f"cannot record: {exc}") from None
        self.stream.recorder = self.recorder

    def close(self) -> None:
        recorder, self.recorder = self.recorder, None
        if recorder is None:
            return
        if self.stream.recorder is recorder:
            self.stream.recorder = None
        try:
            recorder.close()
        except OSError:  # it stopped on its own (disk full): what it wrote is kept
            pass


class RawCapture(StreamFeature):
    """Every byte the stream's byte-stream source reads, to FILE exactly as it came (replay: raw:FILE)."""

    name = "raw_capture"

    def __init__(self, stream, path: Path, overwrite: bool = False) -> None:
        self.stream, self.path, self.overwrite = stream, Path(path), overwrite
        self.file = None
        self.source = None  # the source it was given to (a source swapped in later captures nothing)

    def open(self) -> None:
        try:
            self.file = open(self.path, "wb" if self.overwrite else "xb")
        except OSError as exc:
            raise RuntimeFailure(f"cannot record: {self.path}: {exc.strerror or exc}") from None
        self.source = self.stream.source
        self.source.raw_capture = self.file

    def close(self) -> None:
        file, self.file = self.file, None
        if file is None:
            return
        if self.source.raw_capture is file:
            self.source.raw_capture = None  # its reader writes no more to it
        file.close()


__all__ = ["RawCapture", "RecordFile"]
