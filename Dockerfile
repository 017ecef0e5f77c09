# gaitevo in one image: the base station and the simulated robot agents (see docker-compose.yml).
#
#   docker build -t gaitevo .
#   docker run --rm gaitevo robot-agent trial --json       # one speed trial, rendered headless
#
# BASE is any Debian bookworm image with Python 3.11 and its venv module: the official python image where
# a registry is reachable, or one built from Debian's packages (deploy/debian-base.sh, as
# deploy/check_compose.sh does: podman build --build-arg BASE=localhost/gaitevo-base:bookworm ...).
# The dependencies (pyproject.toml's, with the sim extra) are installed in a layer of their own, before
# the sources are copied: a rebuild after a source change reinstalls only gaitevo. pip's downloads are
# also kept in a build cache (RUN --mount=type=cache) where the index's answers may be cached.
ARG BASE=python:3.11-slim-bookworm
FROM ${BASE}

# Mesa's EGL and OpenGL on the CPU: MuJoCo renders the head camera offscreen with MUJOCO_GL=egl, no GPU,
# no display. (For OSMesa instead: add libosmesa6 and set MUJOCO_GL=osmesa PYOPENGL_PLATFORM=osmesa.)
COPY deploy/system-packages.sh /tmp/system-packages.sh
RUN sh /tmp/system-packages.sh rendering && rm -rf /var/lib/apt/lists/* /tmp/system-packages.sh

ENV MUJOCO_GL=egl \
    PYOPENGL_PLATFORM=egl \
    PYTHONUNBUFFERED=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1 \
    PATH=/opt/venv/bin:$PATH

WORKDIR /opt/gaitevo
COPY pyproject.toml ./
RUN --mount=type=cache,target=/root/.cache/pip \
    python3 -m venv /opt/venv \
    && python3 -c "import tomllib; p = tomllib.load(open('pyproject.toml', 'rb'))['project']; \
print('\n'.join(p['dependencies'] + p['optional-dependencies']['sim']))" >/tmp/requirements.txt \
    && pip install -r /tmp/requirements.txt && rm /tmp/requirements.txt
COPY README.md PROTOCOL.md ./
COPY protocol ./protocol
COPY sim_field ./sim_field
COPY robot_agent ./robot_agent
COPY basestation ./basestation
RUN --mount=type=cache,target=/root/.cache/pip \
    pip install '.[sim]' && robot-agent --help >/dev/null && basestation --help >/dev/null
COPY deploy ./deploy

# Run as a plain user. /data is the working directory: runs go to /data/runs (a volume in compose), and
# certs/ for the secure configurations in deploy/zenoh/ is looked for in /data/certs.
RUN useradd --create-home --uid 1000 gaitevo \
    && mkdir -p /data/runs /data/certs \
    && chown -R gaitevo:gaitevo /data
USER gaitevo
WORKDIR /data
EXPOSE 7447
CMD ["basestation", "--help"]
