#!/usr/bin/env bash
# Videos of runs and modes over real HTTP (see server_media.py).
cd "$(dirname "$0")" && exec /usr/bin/python3 server_media.py
