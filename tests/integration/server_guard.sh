#!/usr/bin/env bash
# Connection limits and deadlines, framing, memory and wall limits (server_guard.py).
cd "$(dirname "$0")" && exec /usr/bin/python3 server_guard.py
