# The test deployment (scripts/container-test, `make container-test`): the pointing proxy with the
# oracle MLLM, the grounding server on the CPU and a simulated robot agent that scans
# breakfast_table, grasps "the handle of the red mug" and exits: code 0 when the gripper holds the
# mug after the lift (the MuJoCo check), 3 when it does not, 1 when the task failed. Run it with
#   docker-compose -f docker/compose.test.yaml up --abort-on-container-exit --exit-code-from agent
# after building the images (the build sections below, or scripts/container-test).
services:
  proxy:
    image: localhost/p2a-proxy:${P2A_TAG:-latest}
    build:
      context: ..
      dockerfile: docker/Dockerfile
      target: proxy
    command: ["--listen", "0.0.0.0:50061", "--backend", "oracle", "--oracle-latency", "0.3"]

  server:
    image: localhost/p2a-server:${P2A_TAG:-latest}
    build:
      context: ..
      dockerfile: docker/Dockerfile
      target: server
    command: ["--listen", "0.0.0.0:50051", "--pointing-proxy", "proxy:50061", "--device", "cpu"]
    depends_on:
      proxy:
        condition: service_healthy

  agent:
    image: localhost/p2a-agent:${P2A_TAG:-latest}
    build:
      context: ..
      dockerfile: docker/Dockerfile
      target: agent
    command: ["--server", "server:50051", "--scenario", "breakfast_table",
              "--prompt", "the handle of the red mug", "--time-scale", "0.2", "--require-hold"]
    # A one-shot task serves no port: the image's health check does not apply.
    healthcheck:
      disable: true
    depends_on:
      server:
        condition: service_healthy
