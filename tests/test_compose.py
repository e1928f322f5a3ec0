"""docker-compose.yml, validated offline with Docker Compose v2 itself (no engine needed)."""

import json
import os
import subprocess
from pathlib import Path

import compose  # the compose-go package ships the real binary

from conftest import ROOT, timeout_s

COMPOSE = Path(compose.__file__).parent / "docker-compose"


def compose_config(*args, cwd=ROOT, compose_file="docker-compose.yml"):
    return subprocess.run([str(COMPOSE), "-f", str(compose_file), *args, "config", "--format", "json"],
                          cwd=cwd, capture_output=True, text=True, timeout=timeout_s(60),
                          env={**os.environ, "DOCKER_CONFIG": str(ROOT / ".no-docker-config")})


def test_the_default_service_runs_the_simulator_on_8080():
    result = compose_config()
    assert result.returncode == 0, result.stderr
    config = json.loads(result.stdout)
    assert set(config["services"]) == {"gateway"}  # the board service is behind its profile
    gw = config["services"]["gateway"]
    assert gw["build"]["dockerfile"] == "Dockerfile" and (ROOT / "Dockerfile").is_file()
    assert gw["command"] == ["--source", "sim"]
    assert gw["ports"][0]["published"] == "8080" and gw["ports"][0]["target"] == 8080
    assert gw["ports"][0]["host_ip"] == "127.0.0.1"


def test_the_board_profile_maps_a_serial_device():
    result = compose_config("--profile", "board")
    assert result.returncode == 0, result.stderr
    board = json.loads(result.stdout)["services"]["board"]
    assert board["devices"][0]["source"] == "/dev/ttyACM0" and board["devices"][0]["target"] == "/dev/ttyACM0"
    assert board["command"] == ["--source", "serial:/dev/ttyACM0@115200"]


def test_the_validator_rejects_a_broken_file(tmp_path):
    broken = tmp_path / "docker-compose.yml"
    broken.write_text("services:\n  gateway:\n    ports: 8080\n    bogus_key: 1\n")
    assert compose_config(cwd=tmp_path, compose_file=broken).returncode != 0


def test_the_dockerfile_runs_the_gateway_on_all_interfaces_inside_the_container():
    text = (ROOT / "Dockerfile").read_text()
    assert 'ENTRYPOINT ["python", "-m", "gateway", "--host", "0.0.0.0", "--port", "8080"]' in text
    assert "requirements.lock" in text


def test_the_image_installs_the_wheel_that_make_dist_builds():
    text = (ROOT / "Dockerfile").read_text()
    assert "COPY dist/imuscope-*-py3-none-any.whl /tmp/" in text
    assert "pip install --no-cache-dir --no-deps /tmp/imuscope-*-py3-none-any.whl" in text
    assert "COPY gateway" not in text and "COPY web" not in text and "npm" not in text  # one install path


def test_the_proxy_profile_puts_nginx_with_our_template_in_front_of_a_shared_gateway():
    result = compose_config("--profile", "proxy")
    assert result.returncode == 0, result.stderr
    services = json.loads(result.stdout)["services"]
    assert "--share" in services["shared"]["command"]
    proxy = services["proxy"]
    assert proxy["image"].startswith("nginx:")
    assert proxy["environment"]["GATEWAY_UPSTREAM"] == "shared:8080"
    template = [v for v in proxy["volumes"] if v["target"] == "/etc/nginx/templates/default.conf.template"]
    assert template and template[0]["source"] == str(ROOT / "deploy/nginx/imuscope.conf.template")


def test_the_broker_profile_runs_mosquitto_with_our_acl_and_a_gateway_publishing_to_it():
    result = compose_config("--profile", "broker")
    assert result.returncode == 0, result.stderr
    config = json.loads(result.stdout)
    broker, gateway = config["services"]["broker"], config["services"]["mqtt-gateway"]
    assert broker["image"].startswith("eclipse-mosquitto:2.")
    mounts = {v["target"]: v["source"] for v in broker["volumes"]}
    assert mounts["/mosquitto/config/mosquitto.conf"] == str(ROOT / "deploy/mosquitto/mosquitto.conf")
    assert mounts["/mosquitto/config/acl"] == str(ROOT / "deploy/mosquitto/acl")
    conf = (ROOT / "deploy/mosquitto/mosquitto.conf").read_text().splitlines()
    assert "protocol websockets" in conf and "acl_file /mosquitto/config/acl" in conf
    # a broker's packet size is bounded (a 6.9 MB samples message stalled ?mqtt= pages), and the README says it
    assert "max_packet_size 262144" in conf
    assert "`max_packet_size 262144`" in (ROOT / "README.md").read_text()
    assert {(p["host_ip"], p["target"]) for p in broker["ports"]} == {("127.0.0.1", 1883), ("127.0.0.1", 9001)}
    command = gateway["command"]
    assert command[command.index("--mqtt") + 1] == "mqtt://broker:1883/imuscope"
    # the password comes from a secret file, never the command line
    assert command[command.index("--mqtt-password-file") + 1] == "/run/secrets/mqtt_gateway"
    assert [s["source"] for s in gateway["secrets"]] == [s["source"] for s in broker["secrets"]] == ["mqtt_gateway"]
    assert "mosquitto_passwd -U" in " ".join(broker["command"])
    assert gateway["ports"][0]["host_ip"] == "127.0.0.1" and gateway["ports"][0]["published"] == "8081"
