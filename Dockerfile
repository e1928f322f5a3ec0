# imuscope gateway + dashboard, installed from the same wheel users install: run `make dist` first
# (it builds dist/imuscope-VERSION-py3-none-any.whl, which carries the dashboard and the firmware images).
# Built by docker-compose.yml (`make dist && docker compose up`).
FROM python:3.11-slim-bookworm
WORKDIR /app
COPY requirements.lock ./
RUN pip install --no-cache-dir -r requirements.lock
COPY dist/imuscope-*-py3-none-any.whl /tmp/
RUN pip install --no-cache-dir --no-deps /tmp/imuscope-*-py3-none-any.whl && rm /tmp/imuscope-*.whl
# a non-root user; the `dialout` group may open serial devices mapped into the container
RUN useradd --create-home --groups dialout imuscope
USER imuscope
EXPOSE 8080
# Inside the container the gateway must listen on all interfaces for the port mapping to reach it;
# docker-compose.yml publishes it on the host's loopback only.
ENTRYPOINT ["python", "-m", "gateway", "--host", "0.0.0.0", "--port", "8080"]
CMD ["--source", "sim"]
HEALTHCHECK --interval=10s --timeout=3s CMD python -c "import urllib.request,sys; sys.exit(urllib.request.urlopen('http://127.0.0.1:8080/healthz', timeout=2).status != 200)"
