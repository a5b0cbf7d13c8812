# The same processes as the embedded demo, one container each, around a Zenoh router.
# Every service reaches the router through configuration only (ANCHORING_ZENOH_CONNECT).
# The gesturer, observer and recorder services join when their issues land.
x-agent: &agent
  image: anchoring:latest
  environment:
    ANCHORING_ZENOH_MODE: client
    ANCHORING_ZENOH_CONNECT: tcp/router:7447
  depends_on:
    router:
      condition: service_started

services:
  router:
    build: .
    image: anchoring:latest
    command: ["router", "--listen", "tcp/0.0.0.0:7447"]
    ports:
      - "127.0.0.1:7447:7447"

  world:
    <<: *agent
    command: ["world", "--scenario", "scenarios/demo.yaml", "--rate", "1.0"]
