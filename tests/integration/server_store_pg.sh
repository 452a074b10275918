#!/usr/bin/env bash
# A fleet of three instances on a throwaway PostgreSQL cluster (server_store_pg.py).
cd "$(dirname "$0")" && exec /usr/bin/python3 server_store_pg.py
