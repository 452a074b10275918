#!/usr/bin/env bash
# The durable store: kill -9, restart, retention, damaged files, a full disk (server_store.py).
cd "$(dirname "$0")" && exec /usr/bin/python3 server_store.py
