# One image for every ScanCloud process; the command picks the role (see docker-compose.yml).
FROM python:3.11-slim
WORKDIR /app
ENV PYTHONUNBUFFERED=1 PIP_NO_CACHE_DIR=1
# torch first, pinned (point pip at a CPU-only wheel index here for a smaller image)
RUN pip install torch==2.13.0
COPY pyproject.toml README.md ./
COPY scancloud scancloud
COPY schemas schemas
COPY migrations migrations
COPY service service
COPY workers workers
COPY clients clients
COPY cli cli
COPY bench bench
RUN pip install .
ENTRYPOINT ["scancloud"]
