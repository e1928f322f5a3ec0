// Sketch glue for protocol v1: Wire, Serial and micros() wired to the Streamer.
#include "../config.h"

#if defined(ARDUINO) && !IMUSCOPE_LEGACY

#include <Arduino.h>

#include "app.h"
#include "streamer.h"
#include "wire_bus.h"

namespace {

class SerialLink : public imu::ByteLink {
 public:
  uint16_t room() override { return (uint16_t)Serial.availableForWrite(); }
  void write(const uint8_t* data, uint8_t len) override { Serial.write(data, len); }
};

imu::WireBus bus;
SerialLink link;
imu::Streamer streamer(bus, link, imu::default_settings());

}  // namespace

void app_setup() {
  Serial.begin(IMUSCOPE_BAUD);
  bus.begin(IMUSCOPE_I2C_HZ, IMUSCOPE_I2C_TIMEOUT_US);
  streamer.begin(micros());
}

void app_loop() {
  while (Serial.available() > 0) streamer.on_byte((uint8_t)Serial.read(), micros());
  streamer.poll(micros());
}

#endif
