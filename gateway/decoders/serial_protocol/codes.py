"""The serial protocol's numbers: frame types, sample flags, command targets, ACK statuses."""

from __future__ import annotations

from enum import IntEnum, IntFlag


class FrameType(IntEnum):
    INFO = 0x01
    SAMPLE = 0x02
    ACK = 0x03
    GET_INFO = 0x10
    START = 0x11
    STOP = 0x12
    SET_ODR = 0x13
    SET_FS = 0x14


class Flags(IntFlag):
    ACCEL_INVALID = 0x01
    GYRO_INVALID = 0x02
    MAG_INVALID = 0x04
    MAG_STALE = 0x08
    OVERRUN = 0x10
    TX_DROPPED = 0x20


class Target(IntEnum):
    RATE = 0
    ACCEL = 1
    GYRO = 2
    MAG = 3


class AckStatus(IntEnum):
    OK = 0
    UNKNOWN_COMMAND = 1
    BAD_LENGTH = 2
    BAD_VALUE = 3
    SENSOR_ABSENT = 4
    BUS_ERROR = 5
