// Generic register-file I2C slave on simavr's TWI IRQ interface (simavr 1.6 message protocol:
// the master raises TWI_IRQ_OUTPUT with START+address, WRITE+data, READ, STOP; a slave answers on
// TWI_IRQ_INPUT with ACK or READ+data, synchronously). Slaves that are not attached never answer,
// so the AVR sees an address NACK.
#ifndef IMUSCOPE_SIM_I2C_SLAVE_H
#define IMUSCOPE_SIM_I2C_SLAVE_H

#include <stdint.h>
#include <simavr/sim_avr.h>
#include <simavr/sim_irq.h>

struct i2c_slave;
typedef struct i2c_slave_ops {
  void (*on_start)(struct i2c_slave *s);                      // addressed: refresh the output registers
  void (*on_write)(struct i2c_slave *s, uint8_t reg, uint8_t v); // default: regs[reg] = v
  uint8_t (*on_read)(struct i2c_slave *s, uint8_t reg);        // default: regs[reg]
  uint8_t (*next)(struct i2c_slave *s, uint8_t reg);           // pointer after a byte (auto-increment rule)
} i2c_slave_ops_t;

typedef struct i2c_slave {
  avr_t *avr;
  avr_irq_t *irq;       // [TWI_IRQ_INPUT] towards the AVR, [TWI_IRQ_OUTPUT] from the AVR
  const char *name;
  uint8_t addr7;
  uint8_t selected;     // address byte (with R/W bit) while addressed, 0 otherwise
  uint8_t index;        // data bytes written since START
  uint8_t ptr;          // register pointer (sub-address without the auto-increment bit)
  uint8_t autoinc;      // auto-increment requested by the sub-address MSB
  uint8_t autoinc_bit;  // 0x80 for the ST accel/gyro, 0 for the LSM303 mag (always increments)
  uint8_t regs[256];
  const i2c_slave_ops_t *ops;
  void *ctx;
  uint32_t transactions;
} i2c_slave_t;

void i2c_slave_init(i2c_slave_t *s, avr_t *avr, const char *name, uint8_t addr7, uint8_t autoinc_bit,
                    const i2c_slave_ops_t *ops, void *ctx);
void i2c_slave_attach(i2c_slave_t *s);
double sim_time_s(const avr_t *avr);

#endif
