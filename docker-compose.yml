# `docker compose up`                          the gateway with the built-in simulator
# `docker compose --profile board up board`    the gateway on a real board (IMUSCOPE_DEVICE, default /dev/ttyACM0)
# Then open http://127.0.0.1:8080/. The port is published on the host's loopback only.
services:
  gateway:
    build: .
    image: imuscope-gateway:0.1.0
    ports:
      - "127.0.0.1:8080:8080"
    command: ["--source", "sim"]
    restart: unless-stopped

  board:
    profiles: ["board"]
    build: .
    image: imuscope-gateway:0.1.0
    ports:
      - "127.0.0.1:8080:8080"
    devices:
      - "${IMUSCOPE_DEVICE:-/dev/ttyACM0}:/dev/ttyACM0"
    group_add:
      - dialout
    command: ["--source", "serial:/dev/ttyACM0@115200"]
    restart: unless-stopped
