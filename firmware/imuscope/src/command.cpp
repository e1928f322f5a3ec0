#include "command.h"

#include "cobs.h"
#include "crc16.h"

namespace proto {

static int8_t payload_length(uint8_t type) {
  switch (type) {
    case T_GET_INFO:
    case T_START:
    case T_STOP:
      return 0;
    case T_SET_ODR:
    case T_SET_FS:
      return 3;
    default:
      return -1;
  }
}

ParseResult parse_command(const uint8_t* block, uint8_t len, Command& cmd) {
  if (len == 0) return ParseResult::Empty;
  uint8_t raw[CommandReader::CAP];
  int n = imu::cobs_decode(block, len, raw, sizeof raw);
  if (n < 0) return ParseResult::CobsError;
  if (n < 3) return ParseResult::LengthError;
  uint16_t crc = (uint16_t)raw[n - 2] | (uint16_t)raw[n - 1] << 8;
  if (imu::crc16(raw, (size_t)n - 2) != crc) return ParseResult::CrcError;
  cmd.type = raw[0];
  cmd.target = 0;
  cmd.value = 0;
  int8_t expected = payload_length(raw[0]);
  if (expected < 0) return ParseResult::UnknownType;
  if (n - 3 != expected) return ParseResult::BadLength;
  if (expected == 3) {
    cmd.target = raw[1];
    cmd.value = (uint16_t)raw[2] | (uint16_t)raw[3] << 8;
  }
  return ParseResult::Ok;
}

bool CommandReader::feed(uint8_t byte, ParseResult& result, Command& cmd) {
  if (byte != 0x00) {
    if (len_ < CAP) {
      buf_[len_++] = byte;
    } else {
      overflow_ = true;
    }
    return false;
  }
  result = overflow_ ? ParseResult::Overflow : parse_command(buf_, len_, cmd);
  len_ = 0;
  overflow_ = false;
  return true;
}

}  // namespace proto
