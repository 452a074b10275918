"""What the example scripts share: the command line (--url, --token,
--json) and the import of cranedyn from this clone when it is not installed."""
import argparse
import json
import os
import sys

try:
    import cranedyn
except ImportError:  # run from a clone without `pip install ./clients/python`
    sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
    import cranedyn


def client_from_args(description, extra=None):
    """(client, args) from the command line; extra(parser) adds options."""
    p = argparse.ArgumentParser(description=description)
    p.add_argument("--url", default=os.environ.get("CRANEDYN_URL", "http://127.0.0.1:8080"),
                   help="the service (default: $CRANEDYN_URL or http://127.0.0.1:8080, as `make run` serves it)")
    p.add_argument("--token", default=os.environ.get("CRANEDYN_TOKEN"), help="bearer token, if the service has one")
    p.add_argument("--json", action="store_true", help="print the figures as JSON (m, N m, ...) instead of a table")
    if extra:
        extra(p)
    args = p.parse_args()
    return cranedyn.Client(args.url, token=args.token), args


def progress(fraction, status):
    """Shows a study's progress on stderr."""
    print("\r  %3.0f %% %s   " % (100 * fraction, status), end="" if status != "done" else "\n",
          file=sys.stderr, flush=True)


def emit_json(obj):
    print(json.dumps(obj, indent=1))
