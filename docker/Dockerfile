# greedy-perspectives, headless: Mesa's llvmpipe through EGL. No X server, no GPU.
#
# Build with `make docker` (IMAGE=greedy-perspectives; EXTRAS=service by default, EXTRAS=service,ray
# for an image that can also run `--executor ray`): it builds the wheel and stages it with
# docker/install.sh in dist/docker/, the build context. Every install step is in docker/install.sh,
# which tests/test_packaging.py runs outside Docker (docs/docker.md).
#
#   docker run --rm --user "$(id -u):$(id -g)" -v "$PWD/results:/results" -v "$PWD/cache:/cache" \
#       greedy-perspectives reproduce
#   docker run --rm -p 8765:8765 greedy-perspectives serve split merge --host 0.0.0.0 --port 8765
ARG PYTHON_VERSION=3.11
FROM python:${PYTHON_VERSION}-slim-bookworm

# the optional dependencies to install with the wheel: `service` for the serve command
ARG EXTRAS="service"
COPY install.sh /opt/greedy-perspectives/install.sh
RUN sh /opt/greedy-perspectives/install.sh apt \
 && sh /opt/greedy-perspectives/install.sh user gp 1000
COPY *.whl /opt/greedy-perspectives/
# A CA bundle for pip behind a TLS-intercepting proxy, as a build secret: mounted for this step
# only, never stored in a layer (`--secret id=ca,src=/etc/ssl/certs/ca-certificates.crt`; without
# it pip uses its own certificates).
RUN --mount=type=secret,id=ca,required=false \
    PIP_NO_CACHE_DIR=1 PIP_DISABLE_PIP_VERSION_CHECK=1 CA_BUNDLE=/run/secrets/ca \
    sh /opt/greedy-perspectives/install.sh python /opt/venv /opt/greedy-perspectives/*.whl "$EXTRAS" \
 && sh /opt/greedy-perspectives/install.sh slim /opt/venv \
 && rm /opt/greedy-perspectives/*.whl

# EGL without a display; the oracle cache on the /cache volume; matplotlib's config in /tmp
# (the image may be run as any uid, --user); Ray, if installed, without its usage report.
ENV PATH=/opt/venv/bin:$PATH \
    EGL_PLATFORM=surfaceless \
    GREEDY_PERSPECTIVES_CACHE=/cache \
    MPLCONFIGDIR=/tmp/matplotlib \
    RAY_USAGE_STATS_ENABLED=0 \
    PYTHONUNBUFFERED=1
USER gp
# The working directory is / so that the commands' default `--out results` is /results.
WORKDIR /
VOLUME ["/results", "/cache"]
# serve's default port; inside a container serve must bind 0.0.0.0 (--host 0.0.0.0)
EXPOSE 8765
ENTRYPOINT ["greedy-perspectives"]
CMD ["--help"]
