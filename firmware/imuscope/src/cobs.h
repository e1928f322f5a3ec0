// Consistent Overhead Byte Stuffing (Cheshire & Baker), standard variant: the encoded block has
// no 0x00 bytes; the caller appends the 0x00 frame delimiter. Encoded size <= len + len/254 + 1.
#ifndef IMUSCOPE_COBS_H
#define IMUSCOPE_COBS_H

#include <stddef.h>
#include <stdint.h>

namespace imu {

inline size_t cobs_max_encoded(size_t len) { return len + len / 254 + 1; }

// Returns the encoded length, or 0 if `cap` is too small. `in` and `out` must not overlap.
size_t cobs_encode(const uint8_t* in, size_t len, uint8_t* out, size_t cap);

// Decodes one block (without its delimiter). Returns the decoded length, or -1 on a malformed
// block (a 0x00 inside, a code byte running past the end, or output over `cap`).
// Decoding in place (out == in) is allowed.
int cobs_decode(const uint8_t* in, size_t len, uint8_t* out, size_t cap);

}  // namespace imu

#endif
