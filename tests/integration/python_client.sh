#!/usr/bin/env bash
# The Python client (clients/python) and its examples against the real server (see python_client.py).
cd "$(dirname "$0")" && exec /usr/bin/python3 python_client.py
