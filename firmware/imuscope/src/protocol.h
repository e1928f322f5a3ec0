// Serial protocol v1: constants shared by the frame encoder and the command parser.
// The byte-by-byte layout is in firmware/PROTOCOL.md; golden vectors in firmware/protocol/.
#ifndef IMUSCOPE_PROTOCOL_H
#define IMUSCOPE_PROTOCOL_H

#include <stdint.h>

namespace proto {

const uint8_t VERSION = 1;

enum Type : uint8_t {
  // device -> host
  T_INFO = 0x01,
  T_SAMPLE = 0x02,
  T_ACK = 0x03,
  // host -> device
  T_GET_INFO = 0x10,
  T_START = 0x11,
  T_STOP = 0x12,
  T_SET_ODR = 0x13,
  T_SET_FS = 0x14,
};

// SAMPLE flags
enum Flag : uint8_t {
  F_ACCEL_INVALID = 1 << 0,  // accel absent or its read failed: accel fields are 0
  F_GYRO_INVALID = 1 << 1,   // gyro absent or its read failed: gyro fields are 0
  F_MAG_INVALID = 1 << 2,    // mag absent or its read failed: mag fields are 0
  F_MAG_STALE = 1 << 3,      // mag not updated since the last frame: fields repeat the last reading
  F_OVERRUN = 1 << 4,        // at least one schedule slot was skipped before this sample
  F_TX_DROPPED = 1 << 5,     // at least one SAMPLE before this one was dropped (serial buffer full)
};

// ACK status
enum AckStatus : uint8_t {
  ACK_OK = 0,
  ACK_UNKNOWN_COMMAND = 1,
  ACK_BAD_LENGTH = 2,
  ACK_BAD_VALUE = 3,
  ACK_SENSOR_ABSENT = 4,
  ACK_BUS_ERROR = 5,
};

// SET_ODR / SET_FS target
enum Target : uint8_t {
  TARGET_RATE = 0,  // the SAMPLE schedule (SET_ODR only), Hz
  TARGET_ACCEL = 1,
  TARGET_GYRO = 2,
  TARGET_MAG = 3,
};

const uint8_t MAX_RAW = 64;                  // type + payload + CRC
const uint8_t MAX_WIRE = MAX_RAW + 1 + 1;    // COBS code byte + 0x00 delimiter (raw < 254)
const uint8_t SAMPLE_PAYLOAD = 25;
const uint8_t INFO_PAYLOAD = 45;
const uint8_t SAMPLE_WIRE = 1 + SAMPLE_PAYLOAD + 2 + 1 + 1;  // 30 bytes on the wire

}  // namespace proto

#endif
