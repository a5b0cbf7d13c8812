# The demo session as a deployment: the same processes as `anchoring demo`, one container
# each, around a Zenoh router. Every service reaches the router through configuration only
# (ANCHORING_ZENOH_CONNECT); none names another's address. The world waits for the two
# agents and the operator and keeps them in lockstep, as in the embedded demo.
#
#   docker compose up --build        # then: docker compose logs -f operator
#   recordings land in the `recordings` volume (/data/recordings), anchors in `anchors`.
#   the live view: Foxglove, Open connection, Foxglove WebSocket, ws://localhost:8765
x-service: &service
  image: anchoring:latest
  environment:
    ANCHORING_ZENOH_MODE: client
    ANCHORING_ZENOH_CONNECT: tcp/router:7447
  depends_on:
    router:
      condition: service_healthy

services:
  router:
    build: .
    image: anchoring:latest
    command: ["router", "--listen", "tcp/0.0.0.0:7447"]
    ports:
      - "127.0.0.1:7447:7447"
    healthcheck:
      test: ["CMD", "anchoring", "health", "--connect", "tcp/127.0.0.1:7447"]
      interval: 5s
      timeout: 10s
      retries: 12

  recorder:
    <<: *service
    command: ["record", "--out", "/data/recordings/demo.mcap", "--scenario", "scenarios/demo.yaml"]
    volumes:
      - recordings:/data/recordings
    stop_signal: SIGTERM
    healthcheck:
      test: ["CMD", "anchoring", "health", "recorder"]
      interval: 5s
      timeout: 10s
      retries: 12

  world:
    <<: *service
    command: ["world", "--scenario", "scenarios/demo.yaml", "--rate", "1.0",
              "--wait-for", "gesturer,observer,operator", "--lockstep", "gesturer,observer,operator"]
    healthcheck:
      test: ["CMD", "anchoring", "health", "--world"]
      interval: 5s
      timeout: 10s
      retries: 60

  gesturer:
    <<: *service
    command: ["gesturer", "--scenario", "scenarios/demo.yaml"]
    healthcheck:
      test: ["CMD", "anchoring", "health", "gesturer"]
      interval: 5s
      timeout: 10s
      retries: 24

  observer:
    <<: *service
    command: ["observer", "--store", "/data/anchors/anchors.json"]
    volumes:
      - anchors:/data/anchors
    healthcheck:
      test: ["CMD", "anchoring", "health", "observer"]
      interval: 5s
      timeout: 10s
      retries: 24

  view:
    <<: *service
    # the session live to Foxglove; not a participant, so nothing waits for it
    command: ["view", "--host", "0.0.0.0", "--port", "8765"]
    ports:
      - "127.0.0.1:8765:8765"

  operator:
    <<: *service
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
