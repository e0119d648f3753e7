# CuffGuard images, built from the repository root:
#   docker build -f docker/Dockerfile --target server  -t cuffguard-server .
#   docker build -f docker/Dockerfile --target adapter -t cuffguard-adapter .
# Settings come from CUFFGUARD_* environment variables (server/cuffguard/api/settings.py, ENV_VARS);
# flags on the command line override them.

# -- web UI: built in a Node stage (needs ../shared for the generated contracts) -------------------
FROM node:20-bookworm-slim AS web
WORKDIR /src
COPY shared/ shared/
COPY web/package.json web/package-lock.json web/
RUN cd web && npm ci --no-audit --no-fund
COPY web/ web/
RUN cd web && npm run build

# -- the Python package, installed once, run as a non-root user --------------------------------------
FROM python:3.11-slim-bookworm AS base
ENV PYTHONUNBUFFERED=1 PIP_NO_CACHE_DIR=1 PIP_DISABLE_PIP_VERSION_CHECK=1
WORKDIR /app
COPY pyproject.toml README.md ./
COPY server/ server/
COPY shared/ shared/
RUN pip install . && useradd --system --uid 10001 --home-dir /app --shell /usr/sbin/nologin cuffguard \
    && mkdir -p /data && chown cuffguard /data
USER cuffguard

# -- a device adapter (kuka-sim, synthetic, camera ...): the command names it ------------------------
FROM base AS adapter
ENTRYPOINT ["cuffguard", "adapter"]
CMD ["kuka-sim", "--id", "sim-1", "--mode", "client", "--connect", "tcp/zenohd:7447"]

# -- the server: API, WebSocket, web UI; the sqlite file lives on the /data volume -------------------
FROM base AS server
COPY --from=web /src/web/dist /app/web/dist
ENV CUFFGUARD_HOST=0.0.0.0 CUFFGUARD_PORT=8000 CUFFGUARD_DB=/data/cuffguard.db CUFFGUARD_WEB_DIR=/app/web/dist \
    CUFFGUARD_ZENOH_MODE=client CUFFGUARD_ZENOH_CONNECT=tcp/zenohd:7447
VOLUME ["/data"]
EXPOSE 8000
HEALTHCHECK --interval=15s --timeout=3s --start-period=20s --retries=3 \
  CMD ["python", "-c", "import json, os, urllib.request; u = 'http://127.0.0.1:%s/api/v1/health' % os.environ.get('CUFFGUARD_PORT', '8000'); assert json.load(urllib.request.urlopen(u, timeout=2))['status'] == 'ok'"]
CMD ["cuffguard", "server"]
