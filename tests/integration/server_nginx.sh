#!/usr/bin/env bash
# nginx in front of the service (deploy/nginx/cranedyn.conf): TLS, the page and API, slow clients and framing through it (server_nginx.py).
cd "$(dirname "$0")" && exec /usr/bin/python3 server_nginx.py
