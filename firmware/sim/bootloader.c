#include "bootloader.h"

#include <errno.h>
#include <stdio.h>
#include <string.h>

#define FLASH_BYTES 0x8000u  // ATmega328P
#define MCUSR_ADDR 0x54      // data-space address of MCUSR (I/O 0x34)
#define PORF 0x01
#define EXTRF 0x02

static uint32_t boot_section_bytes(uint8_t high_fuse) {
  static const uint32_t words[4] = {2048, 1024, 512, 256};  // BOOTSZ1:0 = 00, 01, 10, 11
  return 2 * words[(high_fuse >> 1) & 3];
}

uint32_t boot_reset_address(uint8_t high_fuse) {
  if (high_fuse & 0x01) return 0;  // BOOTRST unprogrammed: reset to the application
  return FLASH_BYTES - boot_section_bytes(high_fuse);
}

static int hex_byte(const char *s, uint8_t *out) {
  unsigned v;
  if (sscanf(s, "%2x", &v) != 1) return -1;
  *out = (uint8_t)v;
  return 0;
}

// One ":LLAAAATT..CC" record into rec (length, address hi/lo, type, data, checksum). Returns its byte count.
static int parse_record(const char *line, uint8_t *rec, size_t cap) {
  if (line[0] != ':') return -1;
  size_t n = 0;
  for (const char *p = line + 1; p[0] && p[1] && p[0] != '\r' && p[0] != '\n'; p += 2) {
    if (n == cap || hex_byte(p, &rec[n])) return -1;
    n++;
  }
  if (n < 5 || n != (size_t)rec[0] + 5) return -1;
  uint8_t sum = 0;
  for (size_t i = 0; i < n; ++i) sum += rec[i];
  return sum == 0 ? (int)n : -1;
}

// marks [addr, addr+len) in the bitmap; 1 if any byte was marked already
static int overlaps(uint8_t *bitmap, uint32_t addr, uint32_t len) {
  int hit = 0;
  for (uint32_t i = addr; i < addr + len; ++i) {
    hit |= bitmap[i / 8] >> (i % 8) & 1;
    bitmap[i / 8] |= (uint8_t)(1u << (i % 8));
  }
  return hit;
}

int bootloader_load(avr_t *avr, const char *hex_path, uint8_t high_fuse, char *err, size_t err_len) {
  FILE *f = fopen(hex_path, "r");
  if (!f) { snprintf(err, err_len, "%s: %s", hex_path, strerror(errno)); return -1; }
  const uint32_t boot = FLASH_BYTES - boot_section_bytes(high_fuse);
  uint32_t base = 0, loaded = 0;
  char line[600];
  uint8_t rec[260], written[FLASH_BYTES / 8] = {0};
  int lineno = 0, rc = 0;
  while (fgets(line, sizeof line, f)) {
    lineno++;
    if (line[0] == '\n' || line[0] == '\r') continue;
    int n = parse_record(line, rec, sizeof rec);
    if (n < 0) { snprintf(err, err_len, "%s:%d: not a valid Intel HEX record", hex_path, lineno); rc = -1; break; }
    uint8_t len = rec[0], type = rec[3];
    uint32_t addr = base + ((uint32_t)rec[1] << 8 | rec[2]);
    if (type == 0x01) break;                                            // end of file
    if (type == 0x02) { base = ((uint32_t)rec[4] << 8 | rec[5]) << 4; continue; }   // extended segment
    if (type == 0x04) { base = ((uint32_t)rec[4] << 8 | rec[5]) << 16; continue; }  // extended linear
    if (type != 0x00) continue;  // 03 / 05: start addresses; the fuse decides where the AVR starts
    if (addr < boot || addr + len > FLASH_BYTES) {
      snprintf(err, err_len, "%s:%d: data at 0x%04X is outside the boot section 0x%04X-0x%04X (high fuse 0x%02X)",
               hex_path, lineno, addr, boot, FLASH_BYTES - 1, high_fuse);
      rc = -1;
      break;
    }
    if (overlaps(written, addr, len)) {  // e.g. a version word placed on top of code that ran too long
      snprintf(err, err_len, "%s:%d: data at 0x%04X overwrites bytes already loaded (the image is too big for its sections)",
               hex_path, lineno, addr);
      rc = -1;
      break;
    }
    memcpy(avr->flash + addr, rec + 4, len);
    loaded += len;
  }
  fclose(f);
  if (!rc && !loaded) { snprintf(err, err_len, "%s: no data records", hex_path); rc = -1; }
  if (rc) return rc;
  avr->fuse[1] = high_fuse;
  avr->reset_pc = boot_reset_address(high_fuse);
  avr->pc = avr->reset_pc;
  return 0;
}

void board_power_on(avr_t *avr) { avr->data[MCUSR_ADDR] = PORF; }

void board_external_reset(avr_t *avr) {
  avr_reset(avr);  // pc = reset_pc; the watchdog's own reset handler may add WDRF
  avr->data[MCUSR_ADDR] |= EXTRF;
}
