# Bi-Adapt inference service: the server extras only (no simulation harness, no SAPIEN).
# Proven on the project's machine by `make docker-smoke` (scripts/docker_smoke.sh).
#
# Build (CPU torch from the PyTorch CPU index, everything else from PyPI):
#   docker build -t biadapt .
# Build offline from a folder of wheels inside the build context (filled by `make wheelhouse`):
#   docker build -t biadapt --build-arg WHEELHOUSE=wheels .
# Build on another base with the same CPython 3.11 (e.g. a local Debian bookworm image with
# python3 and python3-venv, as scripts/docker_smoke.sh makes when no registry is reachable):
#   docker build -t biadapt --build-arg BASE_IMAGE=local/bookworm-python3 .
# GPU: docker build -t biadapt:gpu --build-arg TORCH_VARIANT=cu124 .
#      (a CUDA torch from https://download.pytorch.org/whl/cu124; offline, put that wheel in
#      the wheelhouse instead: TORCH_INDEX_URL=https://download.pytorch.org/whl/cu124 make wheelhouse)
#      docker run --gpus all ...   (needs the NVIDIA container toolkit)
#
# Run:
#   docker run -p 8000:8000 -e BIADAPT_TOKEN=... -v biadapt-data:/data biadapt
# Settings (environment, see service/settings.py):
#   BIADAPT_TOKEN            bearer token for /adapt and checkpoint changes (unset: those are refused)
#   BIADAPT_PORT             listen port, 8000 here; BIADAPT_HOST 0.0.0.0 here so that -p reaches it
#                            (outside a container `biadapt serve` keeps 127.0.0.1)
#   BIADAPT_CHECKPOINT_DIR   the version store, /data/checkpoints here (on the /data volume)
#   BIADAPT_SUPPORTING_SET_DIR  one saved supporting set per task as <dir>/<task>/, e.g. /data/support
#   BIADAPT_BACKBONE         correspondence backbone for /map (default geometric)
#   BIADAPT_TORCH_THREADS, BIADAPT_ADAPT_WORKERS, BIADAPT_MAX_BODY_BYTES, BIADAPT_JOBS_KEPT
# The server runs as uid 10001 (user biadapt). A named volume takes /data's ownership from the
# image; a host folder mounted on /data must be writable by uid 10001 (chown 10001 DIR).
ARG BASE_IMAGE=python:3.11-slim

FROM ${BASE_IMAGE} AS build
ARG TORCH_VARIANT=cpu
ARG TORCH_VERSION=2.13.0
ARG TORCH_INDEX_URL=https://download.pytorch.org/whl/${TORCH_VARIANT}
# A folder of wheels inside the build context; empty = install from the indexes above.
ARG WHEELHOUSE=
# The project's extras: server (FastAPI, torch models) and vision (transformers/diffusers
# for the DINOv2 and DIFT backbones of /map). Never sim: the server does not import SAPIEN.
ARG EXTRAS=server,vision
ENV PIP_NO_CACHE_DIR=1 PIP_DISABLE_PIP_VERSION_CHECK=1
RUN python3 -m venv /opt/venv
# With an empty WHEELHOUSE this copies pyproject.toml alone, which pip never looks at.
COPY pyproject.toml ${WHEELHOUSE} /wheelhouse/
COPY pyproject.toml README.md /src/
COPY biadapt /src/biadapt
COPY contract /src/contract
COPY service /src/service
COPY models /src/models
# torch first, from the chosen variant's index (or the wheelhouse), so the project's range
# cannot pull another build.
RUN set -eu; \
    if [ -n "${WHEELHOUSE}" ]; then from="--no-index --find-links /wheelhouse"; torch_from="$from"; \
    else from=""; torch_from="--index-url ${TORCH_INDEX_URL}"; fi; \
    /opt/venv/bin/pip install $torch_from "torch==${TORCH_VERSION}"; \
    /opt/venv/bin/pip install $from "/src[${EXTRAS}]"

# The runtime stage takes the installed environment only: no wheelhouse, no sources. Its
# metadata comes before the large copy, so that each step stays cheap on any storage driver
# (vfs copies the whole file system per step).
FROM ${BASE_IMAGE}
ENV PYTHONDONTWRITEBYTECODE=1 PYTHONUNBUFFERED=1 PATH=/opt/venv/bin:$PATH \
    BIADAPT_HOST=0.0.0.0 BIADAPT_PORT=8000 BIADAPT_CHECKPOINT_DIR=/data/checkpoints
RUN useradd --create-home --uid 10001 biadapt && mkdir -p /data && chown biadapt /data
VOLUME ["/data"]
EXPOSE 8000
HEALTHCHECK --interval=30s --timeout=5s --start-period=30s --retries=3 \
    CMD python -c "import os, urllib.request; urllib.request.urlopen(f'http://127.0.0.1:{os.environ[\"BIADAPT_PORT\"]}/healthz', timeout=4)"
USER biadapt
WORKDIR /home/biadapt
CMD ["python", "-m", "service"]
COPY --from=build /opt/venv /opt/venv
