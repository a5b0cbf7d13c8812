# The demo session as a deployment: the same processes as `anchoring demo`, one container
# each, around a Zenoh router. Every service reaches the router through configuration only
# (ANCHORING_ZENOH_CONNECT); none names another's address. The world waits for the two
# agents and the operator and keeps them in lockstep, as in the embedded demo.
# Authentication and access control are on (docs/security.md): the `security` service writes
# fresh credentials, the router's ACL and each service's Zenoh config into the `security`
# volume; every service connects with its own (ANCHORING_ZENOH_CONFIG), healthchecks as `health`.
#
#   docker compose up --build        # then: docker compose logs -f operator
#   recordings land in the `recordings` volume (/data/recordings), anchors in `anchors`.
#   the live view: Foxglove, Open connection, Foxglove WebSocket, ws://localhost:8765
x-service: &service
  image: anchoring:latest
  depends_on:
    router:
      condition: service_healthy
  volumes:
    - security:/data/security:ro

x-bus: &bus
  ANCHORING_ZENOH_MODE: client
  ANCHORING_ZENOH_CONNECT: tcp/router:7447

services:
  security:
    build: .
    image: anchoring:latest
    command: ["security", "--scenario", "scenarios/demo.yaml", "--out", "/data/security"]
    volumes:
      - security:/data/security
    restart: "no"

  router:
    build: .
    image: anchoring:latest
    command: ["router", "--listen", "tcp/0.0.0.0:7447", "--config", "/data/security/router.json5"]
    depends_on:
      security:
        condition: service_completed_successfully
    volumes:
      - security:/data/security:ro
    ports:
      - "127.0.0.1:7447:7447"
    healthcheck:
      test: ["CMD", "anchoring", "health", "--connect", "tcp/127.0.0.1:7447",
             "--zenoh-config", "/data/security/health.json5"]
      interval: 5s
      timeout: 10s
      retries: 12

  recorder:
    <<: *service
    environment:
      <<: *bus
      ANCHORING_ZENOH_CONFIG: /data/security/recorder.json5
    command: ["record", "--out", "/data/recordings/demo.mcap", "--scenario", "scenarios/demo.yaml"]
    volumes:
      - recordings:/data/recordings
      - security:/data/security:ro
    stop_signal: SIGTERM
    healthcheck:
      test: ["CMD", "anchoring", "health", "recorder", "--zenoh-config", "/data/security/health.json5"]
      interval: 5s
      timeout: 10s
      retries: 12

  world:
    <<: *service
    environment:
      <<: *bus
      ANCHORING_ZENOH_CONFIG: /data/security/world.json5
    command: ["world", "--scenario", "scenarios/demo.yaml", "--rate", "1.0",
              "--wait-for", "gesturer,observer,operator", "--lockstep", "gesturer,observer,operator"]
    healthcheck:
      test: ["CMD", "anchoring", "health", "--world", "--zenoh-config", "/data/security/health.json5"]
      interval: 5s
      timeout: 10s
      retries: 60

  gesturer:
    <<: *service
    environment:
      <<: *bus
      ANCHORING_ZENOH_CONFIG: /data/security/gesturer.json5
    command: ["gesturer", "--scenario", "scenarios/demo.yaml"]
    healthcheck:
      test: ["CMD", "anchoring", "health", "gesturer", "--zenoh-config", "/data/security/health.json5"]
      interval: 5s
      timeout: 10s
      retries: 24

  observer:
    <<: *service
    environment:
      <<: *bus
      ANCHORING_ZENOH_CONFIG: /data/security/observer.json5
    command: ["observer", "--store", "/data/anchors/anchors.json"]
    volumes:
      - anchors:/data/anchors
      - security:/data/security:ro
    healthcheck:
      test: ["CMD", "anchoring", "health", "observer", "--zenoh-config", "/data/security/health.json5"]
      interval: 5s
      timeout: 10s
      retries: 24

  view:
    <<: *service
    environment:
      <<: *bus
      ANCHORING_ZENOH_CONFIG: /data/security/view.json5
    # the session live to Foxglove; not a participant, so nothing waits for it
    command: ["view", "--host", "0.0.0.0", "--port", "8765"]
    ports:
      - "127.0.0.1:8765:8765"

  operator:
    <<: *service
    environment:
      <<: *bus
      ANCHORING_ZENOH_CONFIG: /data/security/operator.json5
    command: ["operate", "--scenario", "scenarios/demo.yaml"]
    depends_on:
      recorder:
        condition: service_healthy
      gesturer:
        condition: service_healthy
      observer:
        condition: service_healthy
    restart: "no"

volumes:
  recordings:
  anchors:
  security:
