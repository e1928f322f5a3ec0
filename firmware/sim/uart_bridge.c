#define _GNU_SOURCE
#include "uart_bridge.h"

#include <errno.h>
#include <fcntl.h>
#include <poll.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/inotify.h>
#include <termios.h>
#include <time.h>
#include <unistd.h>
#include <simavr/avr_uart.h>
#include <simavr/sim_io.h>

#define OUT_CAP (1u << 20)

static void push_out(uart_bridge_t *u, uint8_t b) {
  if (u->len == u->cap) uart_bridge_flush(u);  // cannot happen in pty mode (the loop stalls first)
  u->buf[(u->head + u->len) % u->cap] = b;
  u->len++;
}

static void tx_hook(struct avr_irq_t *irq, uint32_t value, void *param) {
  (void)irq;
  uart_bridge_t *u = (uart_bridge_t *)param;
  uint8_t b = (uint8_t)value;
  u->tx_bytes++;
  push_out(u, b);
  if (u->hook) u->hook(u->hook_ctx, b);
}
static void xon_hook(struct avr_irq_t *irq, uint32_t value, void *param) { (void)irq; (void)value; ((uart_bridge_t *)param)->xon = 1; }
static void xoff_hook(struct avr_irq_t *irq, uint32_t value, void *param) { (void)irq; (void)value; ((uart_bridge_t *)param)->xon = 0; }

int uart_bridge_init(uart_bridge_t *u, avr_t *avr, int fd_out, uint32_t baud) {
  memset(u, 0, sizeof *u);
  u->avr = avr;
  u->cap = OUT_CAP;
  u->buf = malloc(u->cap);
  u->high_water = 256;  // plus what the kernel's pty buffer holds
  u->xon = 1;
  u->slave_fd = -1;
  u->inotify_fd = -1;
  // simavr charges 11 bit times a byte for TX; pace RX the same way
  u->cycles_per_byte = (avr_cycle_count_t)((uint64_t)avr->frequency * 11 / baud);

  // no console echo, no sleeping on status polls
  uint32_t f = 0;
  avr_ioctl(avr, AVR_IOCTL_UART_GET_FLAGS('0'), &f);
  f &= ~(uint32_t)(AVR_UART_FLAG_STDIO | AVR_UART_FLAG_POLL_SLEEP);
  avr_ioctl(avr, AVR_IOCTL_UART_SET_FLAGS('0'), &f);

  static const char *names[3] = {"8<uart.in", "8<uart.xon", "8<uart.xoff"};
  u->irq = avr_alloc_irq(&avr->irq_pool, 0, 3, names);
  avr_irq_register_notify(u->irq + 0, tx_hook, u);
  avr_irq_register_notify(u->irq + 1, xon_hook, u);
  avr_irq_register_notify(u->irq + 2, xoff_hook, u);
  avr_connect_irq(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUTPUT), u->irq + 0);
  avr_connect_irq(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUT_XON), u->irq + 1);
  avr_connect_irq(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUT_XOFF), u->irq + 2);

  if (fd_out >= 0) { u->fd = fd_out; return 0; }

  u->is_pty = 1;
  u->fd = posix_openpt(O_RDWR | O_NOCTTY);
  if (u->fd < 0 || grantpt(u->fd) || unlockpt(u->fd)) { perror("pty"); return -1; }
  snprintf(u->slave_name, sizeof u->slave_name, "%s", ptsname(u->fd));
  u->slave_fd = open(u->slave_name, O_RDWR | O_NOCTTY);  // keeps the line up and raw between readers
  if (u->slave_fd < 0) { perror(u->slave_name); return -1; }
  struct termios tio;
  tcgetattr(u->slave_fd, &tio);
  cfmakeraw(&tio);
  tcsetattr(u->slave_fd, TCSANOW, &tio);
  fcntl(u->fd, F_SETFL, fcntl(u->fd, F_GETFL) | O_NONBLOCK);
  return 0;
}

int uart_bridge_watch_reader(uart_bridge_t *u) {
  u->inotify_fd = inotify_init1(IN_CLOEXEC);
  if (u->inotify_fd < 0 || inotify_add_watch(u->inotify_fd, u->slave_name, IN_OPEN) < 0) { perror("inotify"); return -1; }
  return 0;
}

int uart_bridge_wait_reader(uart_bridge_t *u, int settle_ms) {
  int in = u->inotify_fd;
  char ev[4096];
  if (read(in, ev, sizeof ev) <= 0) { perror("inotify read"); close(in); return -1; }
  close(in);
  u->inotify_fd = -1;
  struct timespec ts = {settle_ms / 1000, (long)(settle_ms % 1000) * 1000000L};
  nanosleep(&ts, NULL);  // let the reader finish open() (pyserial flushes its input there)
  return 0;
}

int uart_bridge_watch_opens(uart_bridge_t *u) {
  u->inotify_fd = inotify_init1(IN_CLOEXEC | IN_NONBLOCK);
  if (u->inotify_fd < 0 || inotify_add_watch(u->inotify_fd, u->slave_name, IN_OPEN) < 0) { perror("inotify"); return -1; }
  return 0;
}

static void count_opens(uart_bridge_t *u) {
  char ev[4096] __attribute__((aligned(__alignof__(struct inotify_event))));
  ssize_t n;
  while ((n = read(u->inotify_fd, ev, sizeof ev)) > 0)
    for (char *p = ev; p < ev + n; p += sizeof(struct inotify_event) + ((struct inotify_event *)p)->len)
      if (((struct inotify_event *)p)->mask & IN_OPEN) u->opens++;
}

void uart_bridge_discard(uart_bridge_t *u) {
  u->len = 0;
  u->rx_len = 0;
  u->next_rx_cycle = 0;
  if (u->slave_fd >= 0) tcflush(u->slave_fd, TCIFLUSH);
}

// bit times of one byte as simavr charges them (11), at the rate UBRR0 / U2X0 give
static avr_cycle_count_t ubrr_cycles_per_byte(const avr_t *avr) {
  unsigned ubrr = avr->data[0xC4] | (unsigned)(avr->data[0xC5] & 0x0F) << 8;
  int u2x = (avr->data[0xC0] >> 1) & 1;
  return (avr_cycle_count_t)(u2x ? 8 : 16) * (ubrr + 1) * 11;
}

void uart_bridge_queue_rx(uart_bridge_t *u, const uint8_t *p, size_t n) {
  for (size_t i = 0; i < n && u->rx_len < sizeof u->rxq; ++i) {
    u->rxq[(u->rx_head + u->rx_len) % sizeof u->rxq] = p[i];
    u->rx_len++;
  }
}

void uart_bridge_feed_slow(uart_bridge_t *u) {
  if (!u->xon) return;
  uint8_t b = u->rxq[u->rx_head];
  u->rx_head = (u->rx_head + 1) % sizeof u->rxq;
  u->rx_len--;
  u->rx_bytes++;
  if (u->follow_ubrr) u->cycles_per_byte = ubrr_cycles_per_byte(u->avr);
  u->next_rx_cycle = u->avr->cycle + u->cycles_per_byte;
  avr_raise_irq(avr_io_getirq(u->avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_INPUT), b);
}

static void write_some(uart_bridge_t *u) {
  while (u->len) {
    size_t chunk = u->cap - u->head;
    if (chunk > u->len) chunk = u->len;
    ssize_t w = write(u->fd, u->buf + u->head, chunk);
    if (w < 0) {
      if (errno == EINTR) continue;
      if (errno == EAGAIN || errno == EIO) return;  // EIO: no reader on a pty right now; keep the bytes
      perror("uart write");
      u->write_error = 1;
      u->len = 0;
      return;
    }
    u->head = (u->head + (size_t)w) % u->cap;
    u->len -= (size_t)w;
  }
}

void uart_bridge_service(uart_bridge_t *u, int timeout_ms) {
  if (!u->is_pty) {
    if (u->len >= 65536) write_some(u);
    return;
  }
  struct pollfd fds[2] = {{u->fd, POLLIN | (u->len ? POLLOUT : 0), 0}, {u->inotify_fd, POLLIN, 0}};
  if (poll(fds, u->inotify_fd >= 0 ? 2 : 1, timeout_ms) <= 0) return;
  if (fds[1].revents & POLLIN) count_opens(u);
  struct pollfd p = fds[0];
  if (p.revents & POLLOUT) write_some(u);
  if (p.revents & POLLIN) {
    uint8_t in[512];
    size_t room = sizeof u->rxq - u->rx_len;
    ssize_t r = read(u->fd, in, room < sizeof in ? room : sizeof in);
    if (r > 0) uart_bridge_queue_rx(u, in, (size_t)r);
  }
}

void uart_bridge_flush(uart_bridge_t *u) {
  int tries = 0;
  while (u->len && !u->write_error) {
    write_some(u);
    if (u->len && u->is_pty) {
      if (++tries > 50) { fprintf(stderr, "imuscope_sim: reader gone, %zu bytes not delivered\n", u->len); return; }
      struct pollfd p = {u->fd, POLLOUT, 0};
      poll(&p, 1, 100);
    }
  }
}
