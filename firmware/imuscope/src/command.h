// Command parsing (host -> device): collects bytes up to each 0x00 delimiter, COBS-decodes,
// checks the CRC and decodes the command. No I/O inside: fed one byte at a time.
#ifndef IMUSCOPE_COMMAND_H
#define IMUSCOPE_COMMAND_H

#include <stdint.h>

#include "protocol.h"

namespace proto {

struct Command {
  uint8_t type;    // T_GET_INFO ... T_SET_FS (or the unknown type byte)
  uint8_t target;  // SET_ODR / SET_FS
  uint16_t value;  // SET_ODR / SET_FS
};

enum class ParseResult : uint8_t {
  Ok,
  Empty,        // two delimiters in a row: ignore
  Overflow,     // longer than any command: dropped
  CobsError,    // malformed COBS: dropped
  LengthError,  // under 3 bytes after decoding: dropped
  CrcError,     // dropped
  UnknownType,  // good CRC, unknown type: answer ACK_UNKNOWN_COMMAND
  BadLength,    // good CRC, known type, wrong payload length: answer ACK_BAD_LENGTH
};

// Parses one COBS block (without its delimiter).
ParseResult parse_command(const uint8_t* block, uint8_t len, Command& cmd);

class CommandReader {
 public:
  static const uint8_t CAP = 16;  // longest command on the wire is 8 bytes

  // Returns true when a delimiter ended a frame; then `result` (and `cmd` if it carries a type) is set.
  bool feed(uint8_t byte, ParseResult& result, Command& cmd);

 private:
  uint8_t buf_[CAP];
  uint8_t len_ = 0;
  bool overflow_ = false;
};

}  // namespace proto

#endif
