#include "i2c_slave.h"

#include <string.h>
#include <simavr/avr_twi.h>
#include <simavr/sim_io.h>

double sim_time_s(const avr_t *avr) { return (double)avr->cycle / (double)avr->frequency; }

static void ack(i2c_slave_t *s) {
  avr_raise_irq(s->irq + TWI_IRQ_INPUT, avr_twi_irq_msg(TWI_COND_ACK, s->selected, 1));
}

static uint8_t advance(i2c_slave_t *s) {
  if (s->ops && s->ops->next) return s->ops->next(s, s->ptr);
  return s->autoinc ? (uint8_t)(s->ptr + 1) : s->ptr;
}

static void twi_hook(struct avr_irq_t *irq, uint32_t value, void *param) {
  (void)irq;
  i2c_slave_t *s = (i2c_slave_t *)param;
  avr_twi_msg_irq_t v;
  v.u.v = value;

  if (v.u.twi.msg & TWI_COND_STOP) {
    s->selected = 0;
    s->index = 0;
  }
  if (v.u.twi.msg & TWI_COND_START) {
    s->selected = 0;
    s->index = 0;
    if ((v.u.twi.addr >> 1) == s->addr7) {
      s->selected = v.u.twi.addr;
      s->transactions++;
      if (s->ops && s->ops->on_start) s->ops->on_start(s);
      ack(s);
    }
  }
  if (!s->selected) return;
  if (v.u.twi.msg & TWI_COND_WRITE) {
    ack(s);
    if (s->index == 0) {  // sub-address
      s->ptr = v.u.twi.data & (uint8_t)~s->autoinc_bit;
      s->autoinc = s->autoinc_bit ? (v.u.twi.data & s->autoinc_bit) != 0 : 1;
    } else {
      if (s->ops && s->ops->on_write) s->ops->on_write(s, s->ptr, v.u.twi.data);
      else s->regs[s->ptr] = v.u.twi.data;
      s->ptr = advance(s);
    }
    s->index++;
  }
  if (v.u.twi.msg & TWI_COND_READ) {
    uint8_t d = (s->ops && s->ops->on_read) ? s->ops->on_read(s, s->ptr) : s->regs[s->ptr];
    s->ptr = advance(s);
    avr_raise_irq(s->irq + TWI_IRQ_INPUT, avr_twi_irq_msg(TWI_COND_READ, s->selected, d));
  }
}

void i2c_slave_init(i2c_slave_t *s, avr_t *avr, const char *name, uint8_t addr7, uint8_t autoinc_bit,
                    const i2c_slave_ops_t *ops, void *ctx) {
  memset(s, 0, sizeof *s);
  static const char *names[2] = {[TWI_IRQ_INPUT] = "8>i2c.out", [TWI_IRQ_OUTPUT] = "32<i2c.in"};
  s->avr = avr;
  s->name = name;
  s->addr7 = addr7;
  s->autoinc_bit = autoinc_bit;
  s->ops = ops;
  s->ctx = ctx;
  s->irq = avr_alloc_irq(&avr->irq_pool, 0, 2, names);
  avr_irq_register_notify(s->irq + TWI_IRQ_OUTPUT, twi_hook, s);
}

void i2c_slave_attach(i2c_slave_t *s) {
  avr_connect_irq(s->irq + TWI_IRQ_INPUT, avr_io_getirq(s->avr, AVR_IOCTL_TWI_GETIRQ(0), TWI_IRQ_INPUT));
  avr_connect_irq(avr_io_getirq(s->avr, AVR_IOCTL_TWI_GETIRQ(0), TWI_IRQ_OUTPUT), s->irq + TWI_IRQ_OUTPUT);
}
