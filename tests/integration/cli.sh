#!/usr/bin/env bash
# The cranesim command end to end: outputs, formats and exit codes; the
# deployment files against the binaries' --help.
set -u
cd "$(dirname "$0")/../.."
exec python3 tests/integration/cli_test.py
