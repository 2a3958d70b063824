# fvs-rsi: the RSI visual-servo service for a real robot cell (and the bundled emulator/demo).
#   docker build -t fvs-rsi .
#   docker run --network host -v $PWD/cell.toml:/etc/fvs-rsi/config.toml fvs-rsi
# Stage 1 builds a wheel; stage 2 is a slim runtime with only what the service needs.
FROM python:3.11-slim AS build
WORKDIR /src
COPY pyproject.toml README.md ./
COPY fvs_rsi ./fvs_rsi
COPY sim ./sim
RUN pip wheel --no-cache-dir --wheel-dir /wheels .

FROM python:3.11-slim
# pyrealsense2 loads libusb at import time.
RUN apt-get update \
    && apt-get install -y --no-install-recommends libusb-1.0-0 \
    && rm -rf /var/lib/apt/lists/*
COPY --from=build /wheels /wheels
RUN pip install --no-cache-dir /wheels/*.whl && rm -rf /wheels
COPY config/example.toml /etc/fvs-rsi/config.toml
RUN useradd --system --uid 10001 --no-create-home --shell /usr/sbin/nologin fvs
USER fvs
ENV FVS_CONFIG=/etc/fvs-rsi/config.toml \
    PYTHONUNBUFFERED=1
EXPOSE 49152/udp
ENTRYPOINT ["fvs-rsi"]
CMD ["serve"]
