# imuscope gateway + dashboard. Built by docker-compose.yml (`docker compose up`).
# Stage 1: the dashboard's npm packages (three.js, uPlot) from the lock file.
FROM node:20-bookworm-slim AS web
WORKDIR /app/web
COPY web/package.json web/package-lock.json ./
RUN npm ci --no-audit --no-fund --loglevel=error

# Stage 2: the Python gateway, serving the dashboard from /app/web.
FROM python:3.11-slim-bookworm
WORKDIR /app
COPY requirements.lock ./
RUN pip install --no-cache-dir -r requirements.lock
COPY gateway ./gateway
COPY web ./web
COPY --from=web /app/web/node_modules ./web/node_modules
# a non-root user; the `dialout` group may open serial devices mapped into the container
RUN useradd --create-home --groups dialout imuscope
USER imuscope
EXPOSE 8080
# Inside the container the gateway must listen on all interfaces for the port mapping to reach it;
# docker-compose.yml publishes it on the host's loopback only.
ENTRYPOINT ["python", "-m", "gateway", "--host", "0.0.0.0", "--port", "8080"]
CMD ["--source", "sim"]
HEALTHCHECK --interval=10s --timeout=3s CMD python -c "import urllib.request,sys; sys.exit(urllib.request.urlopen('http://127.0.0.1:8080/healthz', timeout=2).status != 200)"
