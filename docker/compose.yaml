# A real deployment on a GPU host (docs/DEPLOYMENT.md): the grounding server on the GPU(s) and
# the pointing proxy in front of an MLLM host that serves Molmo over vLLM's OpenAI-compatible
# API. Robots run p2a-agent on their own machines and point it at SERVER_HOST:50051.
#   P2A_MLLM_URL=http://mllm1:8000 P2A_SERVER_ADDRESS=gpu1:50051 docker-compose -f docker/compose.yaml up -d
# Variables: P2A_MLLM_URL (required: the MLLM host), P2A_MLLM_MODEL (the model vLLM serves,
# default allenai/Molmo-7B-D-0924), P2A_SERVER_ADDRESS (host:port robots reach this server at,
# required: its sessions' follow-up calls go there), P2A_TAG (image tag, default latest).
services:
  proxy:
    image: localhost/p2a-proxy:${P2A_TAG:-latest}
    build:
      context: ..
      dockerfile: docker/Dockerfile
      target: proxy
    command: ["--listen", "0.0.0.0:50061", "--backend", "openai",
              "--base-url", "${P2A_MLLM_URL:?set P2A_MLLM_URL to the MLLM host, e.g. http://mllm1:8000}",
              "--model", "${P2A_MLLM_MODEL:-allenai/Molmo-7B-D-0924}", "--point-format", "molmo"]
    restart: unless-stopped

  server:
    image: localhost/p2a-server-cuda:${P2A_TAG:-latest}
    build:
      context: ..
      dockerfile: docker/Dockerfile.server-cuda
    command: ["--listen", "0.0.0.0:50051", "--pointing-proxy", "proxy:50061", "--device", "cuda",
              "--session-dir", "/var/lib/p2a/sessions", "--metrics-listen", "0.0.0.0:9090",
              "--advertise-address",
              "${P2A_SERVER_ADDRESS:?set P2A_SERVER_ADDRESS to the host:port robots reach this server at, e.g. gpu1:50051}"]
    # The metrics have no token of their own: published on the host's loopback only (inside
    # the container the server listens on all its addresses, so that the port is reachable).
    ports:
      - "50051:50051"
      - "127.0.0.1:9090:9090"
    volumes:
      - sessions:/var/lib/p2a/sessions
    deploy:
      resources:
        reservations:
          devices:
            - driver: nvidia
              count: all
              capabilities: [gpu]
    depends_on:
      proxy:
        condition: service_healthy
    restart: unless-stopped

volumes:
  sessions:
