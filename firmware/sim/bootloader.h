// A UNO that starts from its bootloader: the bootloader image (Intel HEX) in the boot section of
// an otherwise erased (0xFF) flash, the reset vector where the high fuse's BOOTRST/BOOTSZ put it,
// and the reset causes in MCUSR that a bootloader such as Optiboot looks at (power-on, external
// reset from the USB-serial chip's DTR, watchdog).
#ifndef IMUSCOPE_SIM_BOOTLOADER_H
#define IMUSCOPE_SIM_BOOTLOADER_H

#include <stddef.h>
#include <stdint.h>
#include <simavr/sim_avr.h>

#define UNO_HIGH_FUSE 0xDE  // boards.txt: BOOTSZ = 256 words (512 B at 0x7E00), BOOTRST programmed

// Byte address of the reset vector for an ATmega328P high fuse (BOOTRST programmed: the boot section).
uint32_t boot_reset_address(uint8_t high_fuse);
// Reads an Intel HEX bootloader into avr->flash (the rest stays 0xFF) and points the reset vector
// (avr->reset_pc and pc) at the boot section. 0 on success; else a reason in err.
int bootloader_load(avr_t *avr, const char *hex_path, uint8_t high_fuse, char *err, size_t err_len);
// MCUSR after power-on (PORF): a bootloader jumps straight to the application.
void board_power_on(avr_t *avr);
// The reset the UNO's DTR line gives (EXTRF): the bootloader waits for an upload.
void board_external_reset(avr_t *avr);

#endif
