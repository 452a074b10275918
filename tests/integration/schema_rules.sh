#!/usr/bin/env bash
# The validator and schemas/spec.json agree on every bad and good spec (see schema_rules.py).
cd "$(dirname "$0")" && exec /usr/bin/python3 schema_rules.py
