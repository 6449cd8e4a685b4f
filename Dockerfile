# Bi-Adapt inference service.  Untested here (no Docker engine on the build machine).
#   CPU (default):  docker build -t biadapt .
#   GPU:            docker build -t biadapt:gpu --build-arg TORCH_VARIANT=cu124 .
#                   docker run --gpus all ...   (needs the NVIDIA container toolkit)
#   Run:            docker run -p 8000:8000 -e BIADAPT_TOKEN=... -v $PWD/runs:/data biadapt
# Inside the container the server listens on 0.0.0.0 so that -p can reach it; outside,
# `biadapt serve` keeps the 127.0.0.1 default.
ARG PYTHON_IMAGE=python:3.11-slim
FROM ${PYTHON_IMAGE}

ARG TORCH_VARIANT=cpu
ARG TORCH_VERSION=2.13.0
ENV PYTHONDONTWRITEBYTECODE=1 PYTHONUNBUFFERED=1 PIP_NO_CACHE_DIR=1 \
    BIADAPT_HOST=0.0.0.0 BIADAPT_PORT=8000 BIADAPT_CHECKPOINT_DIR=/data/checkpoints

WORKDIR /app
# torch first, from the index of the chosen variant, so the project's range cannot pull another build.
RUN pip install "torch==${TORCH_VERSION}" --index-url "https://download.pytorch.org/whl/${TORCH_VARIANT}"
COPY pyproject.toml README.md ./
COPY biadapt ./biadapt
COPY client ./client
COPY service ./service
COPY models ./models
RUN pip install ".[server,vision]"

RUN useradd --create-home --uid 10001 biadapt && mkdir -p /data && chown biadapt /data
USER biadapt
VOLUME ["/data"]
EXPOSE 8000
HEALTHCHECK --interval=30s --timeout=5s --start-period=30s --retries=3 \
    CMD python -c "import os, urllib.request; urllib.request.urlopen(f'http://127.0.0.1:{os.environ[\"BIADAPT_PORT\"]}/healthz', timeout=4)"
CMD ["python", "-m", "service"]
