# `docker compose up`                          the gateway with the built-in simulator
# `docker compose --profile board up board`    the gateway on a real board (IMUSCOPE_DEVICE, default /dev/ttyACM0)
# `docker compose --profile proxy up`          a shared gateway behind nginx (TLS), see below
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

  # `docker compose --profile proxy up`: a shared gateway behind nginx with TLS, for many viewers.
  # Put cert.pem and key.pem in IMUSCOPE_TLS_DIR (default ./deploy/tls); the viewer and operator links
  # are in the `shared` service's log (use the proxy's host name and port 443 in them).
  shared:
    profiles: ["proxy"]
    build: .
    image: imuscope-gateway:0.1.0
    command: ["--source", "${IMUSCOPE_SOURCE:-sim}", "--share", "--max-viewers", "2000"]
    expose:
      - "8080"
    restart: unless-stopped

  proxy:
    profiles: ["proxy"]
    image: nginx:1.27-alpine
    depends_on:
      - shared
    ports:
      - "443:443"
    environment:
      GATEWAY_UPSTREAM: "shared:8080"
      PROXY_PORT: "443"
      TLS_CERT: /etc/imuscope/tls/cert.pem
      TLS_KEY: /etc/imuscope/tls/key.pem
    volumes:
      - ./deploy/nginx/imuscope.conf.template:/etc/nginx/templates/default.conf.template:ro
      - ${IMUSCOPE_TLS_DIR:-./deploy/tls}:/etc/imuscope/tls:ro
    restart: unless-stopped
