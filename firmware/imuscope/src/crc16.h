// CRC-16/CCITT-FALSE: poly 0x1021, init 0xFFFF, no reflection, xorout 0; check("123456789") = 0x29B1.
// Same as Python's binascii.crc_hqx(data, 0xFFFF).
#ifndef IMUSCOPE_CRC16_H
#define IMUSCOPE_CRC16_H

#include <stddef.h>
#include <stdint.h>

namespace imu {

const uint16_t CRC16_INIT = 0xFFFF;

uint16_t crc16_update(uint16_t crc, uint8_t byte);
uint16_t crc16(const uint8_t* data, size_t len, uint16_t crc = CRC16_INIT);

}  // namespace imu

#endif
