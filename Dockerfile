# fvs-rsi: the RSI visual-servo service for a real robot cell (and the bundled emulator/demo).
#   docker build -t fvs-rsi .                                   # online: python:3.11-slim + PyPI
#   docker build -t fvs-rsi --build-arg BASE=fvs-rsi-base:bookworm --build-arg WHEELS=wheels .
#                                      # offline: a local base, every wheel from ./wheels (no index)
#   docker run --network host --cap-add SYS_NICE --ulimit rtprio=95 \
#       -v $PWD/cell.toml:/etc/fvs-rsi/config.toml fvs-rsi
# The image holds no config: a cell's config is mounted, never baked (without one, serve exits 2).
# scripts/docker-test.sh makes the offline base (debootstrap) and wheels, builds and checks it.
# Stage 1 installs the package into a venv; stage 2 is the runtime with only that venv and libusb.
ARG BASE=python:3.11-slim

FROM ${BASE} AS build
# A directory in the build context holding every wheel the package needs (`pip wheel`, with the
# project's own); empty: pip builds the package from source here and asks the index.
ARG WHEELS=
RUN python3 -m venv /opt/fvs-rsi
COPY pyproject.toml README.md /src/
COPY fvs_rsi /src/fvs_rsi
COPY sim /src/sim
# Without WHEELS this copies only pyproject.toml (COPY needs a source), which pip never reads.
COPY ${WHEELS:-pyproject.toml} /wheels/
RUN if [ -n "$WHEELS" ]; then \
        /opt/fvs-rsi/bin/pip install --no-cache-dir --no-index --find-links /wheels fvs-rsi; \
    else \
        /opt/fvs-rsi/bin/pip install --no-cache-dir /src; \
    fi

FROM ${BASE}
# pyrealsense2 loads libusb at import time. The offline base has it already (and no index to ask).
RUN if ! ldconfig -p | grep -q 'libusb-1.0.so.0'; then \
        apt-get update \
        && apt-get install -y --no-install-recommends libusb-1.0-0 \
        && rm -rf /var/lib/apt/lists/*; \
    fi \
    && useradd --system --uid 10001 --create-home --shell /usr/sbin/nologin fvs \
    && mkdir -p /etc/fvs-rsi /run/fvs-rsi \
    && chown fvs /run/fvs-rsi
COPY --from=build /opt/fvs-rsi /opt/fvs-rsi
USER fvs
# matplotlib (the demo's plots, imported by the CLI) builds its font cache in the home directory
# once, here, not at every start of a container.
RUN /opt/fvs-rsi/bin/python3 -c 'import matplotlib.font_manager'
# FVS_STATUS_FILE: serve rewrites it with its once-a-second summary; the HEALTHCHECK asks that it
# be fresh (the event loop runs and supervises). FVS_CONTAINER tells serve where it runs (hints).
ENV PATH=/opt/fvs-rsi/bin:$PATH \
    FVS_CONFIG=/etc/fvs-rsi/config.toml \
    FVS_CONTAINER=1 \
    FVS_STATUS_FILE=/run/fvs-rsi/status.json \
    PYTHONUNBUFFERED=1
EXPOSE 49152/udp
HEALTHCHECK --interval=10s --timeout=3s --start-period=60s --retries=3 \
    CMD find "$FVS_STATUS_FILE" -newermt '-5 seconds' | grep -q . || exit 1
# SIGTERM starts the ramped stop and Stop = 1 to the robot; it takes well under a second
# (scripts/docker-test.sh check 4 measures it). Docker's default stop timeout (10 s, or
# `docker stop -t` / `docker run --stop-timeout`) leaves room for it before SIGKILL.
STOPSIGNAL SIGTERM
ENTRYPOINT ["fvs-rsi"]
CMD ["serve"]
