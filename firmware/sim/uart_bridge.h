// UART0 <-> host bridge with back-pressure. Bytes the AVR sends are queued here; in pty mode the
// run loop stops advancing simulated time while the queue is above a high-water mark (the reader
// stalls -> the simulated board stalls; nothing is dropped). In file mode writes block.
// Host -> AVR bytes (from the pty, or scheduled with --send-at) enter UART0 RX one byte per byte time.
#ifndef IMUSCOPE_SIM_UART_BRIDGE_H
#define IMUSCOPE_SIM_UART_BRIDGE_H

#include <stddef.h>
#include <stdint.h>
#include <simavr/sim_avr.h>
#include <simavr/sim_irq.h>

typedef void (*uart_tx_hook_t)(void *ctx, uint8_t byte);

typedef struct uart_bridge {
  avr_t *avr;
  avr_irq_t *irq;          // own IRQs: [0] byte from the AVR, [1] XON, [2] XOFF
  int fd;                  // output: file or pty master
  int is_pty;
  int inotify_fd;          // watches the slave for a reader's open() (-1: not watching)
  int opens;               // opens of the slave seen by uart_bridge_service (uart_bridge_watch_opens)
  int follow_ubrr;         // pace host -> AVR bytes at the UART's programmed rate, not the fixed baud
  int slave_fd;            // our own handle on the pty slave (kept open, raw)
  char slave_name[128];
  uint8_t *buf;            // output ring
  size_t cap, head, len;
  size_t high_water;
  uint8_t rxq[4096];       // host -> AVR
  size_t rx_head, rx_len;
  int xon;
  avr_cycle_count_t next_rx_cycle, cycles_per_byte;
  uint64_t tx_bytes, rx_bytes, stall_polls;
  int write_error;
  uart_tx_hook_t hook;
  void *hook_ctx;
} uart_bridge_t;

// fd_out >= 0: write to that file descriptor (blocking). fd_out < 0: create a pty.
int uart_bridge_init(uart_bridge_t *u, avr_t *avr, int fd_out, uint32_t baud);
// pty mode: start watching for a reader (call before publishing the pty name)
int uart_bridge_watch_reader(uart_bridge_t *u);
// pty mode: block until some process opens the slave (inotify IN_OPEN), then wait settle_ms.
int uart_bridge_wait_reader(uart_bridge_t *u, int settle_ms);
// pty mode: keep noticing every open() of the slave while running (non-blocking; counted in `opens`
// by uart_bridge_service): the USB-serial chip's DTR pulse that resets an UNO when a port opens.
int uart_bridge_watch_opens(uart_bridge_t *u);
// a new reader sees the board from now on: drop queued bytes both ways and the pty's unread input
void uart_bridge_discard(uart_bridge_t *u);
// queue host -> AVR bytes
void uart_bridge_queue_rx(uart_bridge_t *u, const uint8_t *p, size_t n);
// push at most one queued RX byte into the AVR if its time has come; cheap, call often
static inline void uart_bridge_feed(uart_bridge_t *u);
// move bytes: write queued output, read host input (pty). timeout_ms for poll (0 = none).
void uart_bridge_service(uart_bridge_t *u, int timeout_ms);
static inline int uart_bridge_must_stall(const uart_bridge_t *u) { return u->is_pty && u->len >= u->high_water; }
void uart_bridge_flush(uart_bridge_t *u);  // write everything (blocking poll in pty mode)

void uart_bridge_feed_slow(uart_bridge_t *u);
static inline void uart_bridge_feed(uart_bridge_t *u) {
  if (u->rx_len && u->avr->cycle >= u->next_rx_cycle) uart_bridge_feed_slow(u);
}

#endif
