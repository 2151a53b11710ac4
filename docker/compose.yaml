# docker compose -f docker/compose.yaml up --build
services:
  phri:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    ports:
      - "127.0.0.1:8080:8080"
    environment:
      PHRI_TOKEN: ${PHRI_TOKEN:?set PHRI_TOKEN to the API token}
    volumes:
      - phri-data:/data
    restart: unless-stopped
volumes:
  phri-data:
