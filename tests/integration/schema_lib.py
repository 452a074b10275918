"""The JSON Schemas of schemas/ (draft 2020-12) with a validator from
Debian's python3-jsonschema; their cross-references ("spec.json",
"result.json", ...) resolve among the files of the folder, as they do
under /api/v1/schemas/ on the server."""
import glob
import json
import os
import warnings

import jsonschema

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
BASE = "http://cranedyn.localhost/api/v1/schemas/"  # a base URI for resolving, never fetched


def load_all():
    """{file name: schema} of every schemas/*.json."""
    out = {}
    for f in sorted(glob.glob(os.path.join(ROOT, "schemas", "*.json"))):
        with open(f) as fh:
            out[os.path.basename(f)] = json.load(fh)
    return out


SCHEMAS = load_all()
STORE = {BASE + k: v for k, v in SCHEMAS.items()}


def _no_fetch(uri):
    """A reference outside the store is an error of the schemas, never a download."""
    raise jsonschema.RefResolutionError("%s is not in schemas/ (nothing is fetched)" % uri)


def validator(schema, base=BASE + "openapi.json"):
    """A Draft 2020-12 validator of schema, with refs resolved in the folder."""
    with warnings.catch_warnings():  # RefResolver is deprecated in newer releases, not in Debian 12's
        warnings.simplefilter("ignore", DeprecationWarning)
        res = jsonschema.RefResolver(base, schema, store=STORE, handlers={"http": _no_fetch, "https": _no_fetch})
    return jsonschema.Draft202012Validator(schema, resolver=res)


def named(name):
    """Validator of schemas/<name>."""
    return validator(SCHEMAS[name], BASE + name)


def errors(v, doc, limit=5):
    """Up to limit "path: message" strings of doc against validator v."""
    out = []
    for e in v.iter_errors(doc):
        out.append("%s: %s" % ("/".join(str(p) for p in e.absolute_path), e.message[:200]))
        if len(out) >= limit:
            break
    return out
