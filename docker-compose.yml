# `docker compose up`                          the gateway with the built-in simulator
# `docker compose --profile board up board`    the gateway on a real board (IMUSCOPE_DEVICE, default /dev/ttyACM0)
# `docker compose --profile proxy up`          a shared gateway behind nginx (TLS), see below
# `docker compose --profile broker up`         Mosquitto and a gateway publishing to it (deploy/mosquitto/)
# Then open http://127.0.0.1:8080/. The port is published on the host's loopback only.
# The image installs the wheel from `make dist` (dist/imuscope-*.whl): run that first.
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
    # the proxy passes on the visitor's Host (IMUSCOPE_PUBLIC_HOST: the name they use) and X-Forwarded-For
    # (trusted from the compose network only)
    command: ["--source", "${IMUSCOPE_SOURCE:-sim}", "--share", "--max-viewers", "2000",
              "--allow-host", "${IMUSCOPE_PUBLIC_HOST:-localhost}", "--trusted-proxy", "172.16.0.0/12"]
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

  # `docker compose --profile broker up`: Mosquitto (MQTT on 1883, MQTT over WebSocket on 9001) and a gateway
  # publishing every stream to it; dashboard through the broker:
  # http://127.0.0.1:8081/?mqtt=ws://127.0.0.1:9001&stream=main. The gateway's login is the secret file
  # (one line imuscope-gateway:PASSWORD, IMUSCOPE_MQTT_PASSWORD_FILE, default deploy/mosquitto/gateway.password):
  # the gateway reads it, the broker hashes it into its password file. Viewers read only (deploy/mosquitto/acl).
  broker:
    profiles: ["broker"]
    image: eclipse-mosquitto:2.0.20
    ports:
      - "127.0.0.1:1883:1883"
      - "127.0.0.1:9001:9001"
    secrets:
      - mqtt_gateway
    volumes:
      - ./deploy/mosquitto/mosquitto.conf:/mosquitto/config/mosquitto.conf:ro
      - ./deploy/mosquitto/acl:/mosquitto/config/acl:ro
    command: ["sh", "-c", "cp /run/secrets/mqtt_gateway /mosquitto/data/passwd && mosquitto_passwd -U /mosquitto/data/passwd
              && chown mosquitto /mosquitto/data/passwd && chmod 0600 /mosquitto/data/passwd
              && exec mosquitto -c /mosquitto/config/mosquitto.conf"]
    restart: unless-stopped

  mqtt-gateway:
    profiles: ["broker"]
    build: .
    image: imuscope-gateway:0.1.0
    depends_on:
      - broker
    ports:
      - "127.0.0.1:8081:8080"
    secrets:
      - mqtt_gateway
    command: ["--source", "${IMUSCOPE_SOURCE:-sim}", "--mqtt", "mqtt://broker:1883/imuscope",
              "--mqtt-password-file", "/run/secrets/mqtt_gateway"]
    restart: unless-stopped

secrets:
  mqtt_gateway:
    file: ${IMUSCOPE_MQTT_PASSWORD_FILE:-./deploy/mosquitto/gateway.password}
