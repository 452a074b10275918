"""Checks real answers of crane-server against server/openapi.json: the
operation of the method and path, the documented status, the documented
content type and, for JSON, the body against the response's schema (with
its references into schemas/) by a real JSON Schema validator. A suite
installs it with install(T), and every Server.request is checked."""
import json
import os
import re
import sys
import threading

sys.path.insert(0, os.path.dirname(__file__))
import schema_lib  # noqa: E402
import server_lib  # noqa: E402

with open(os.path.join(schema_lib.ROOT, "server", "openapi.json")) as f:
    DOC = json.load(f)
DOC_URI = "http://cranedyn.localhost/api/v1/openapi.json"  # the schemas' base (schema_lib.BASE) is beside it


def _template(p):
    rx = ""
    for part in re.split(r"(\{[^}]+\})", p):
        if part.startswith("{"):
            rx += ".+" if part == "{path}" else "[^/]+"
        else:
            rx += re.escape(part)
    return re.compile("^" + rx + "$")


# the route table's order: a literal path before the catch-all
ROUTES = [(p, _template(p)) for p in DOC["paths"]]
_validators = {}


def _validator(schema):
    key = json.dumps(schema, sort_keys=True)
    if key not in _validators:
        _validators[key] = schema_lib.validator(schema, DOC_URI)
        _validators[key].resolver.store[DOC_URI] = DOC
        _validators[key].resolver.push_scope(DOC_URI)
    return _validators[key]


def operation(method, path):
    """(template, operation) documented for method and path, or (template, None)."""
    path = path.split("?", 1)[0]
    for p, rx in ROUTES:
        if p == "/{path}" and (path.startswith("/api/") or path == "/api"):
            continue
        if rx.match(path):
            return p, DOC["paths"][p].get("get" if method == "HEAD" else method.lower())
    return None, None


PROBLEM = {"$ref": "#/components/schemas/Problem"}


def check(method, path, status, headers, body):
    """List of what disagrees with the document (empty when the answer is documented)."""
    what = "%s %s -> %d" % (method, path, status)
    tpl, op = operation(method, path)
    ctype = headers.get("content-type", "").split(";")[0].strip()
    if method == "OPTIONS":
        return [] if status in (204, 401, 404) else [what + ": OPTIONS answers 204 (or 404 off the routes)"]
    if op is None or status == 405:
        # an unknown path or a method the route does not take: a documented
        # problem (info.description), and nothing else
        schema, ok_status = PROBLEM, status in (404, 405) and (tpl is None) == (status == 404)
        if not ok_status:
            return [what + ": neither a route of the document nor its 404/405"]
    else:
        resp = op["responses"].get(str(status))
        if resp is None:
            return [what + ": status not documented for %s %s" % (op["operationId"], tpl)]
        content = resp.get("content")
        if not content:
            return [] if not body else [what + ": a body where the document gives none"]
        media = content.get(ctype) or content.get("*/*")
        if media is None:
            return [what + ": content type %r not documented (%s)" % (ctype, ", ".join(content))]
        schema = media.get("schema", {})
    if method == "HEAD" or status == 304:
        return []
    if not (ctype.endswith("json")):
        return []
    try:
        doc = json.loads(body)
    except ValueError as e:
        return [what + ": not JSON: %s" % e]
    errs = schema_lib.errors(_validator(schema), doc, 3)
    return [what + ": " + e for e in errs]


class Recorder:
    """Counts the answers checked and the disagreements."""

    def __init__(self, T):
        self.T = T
        self.n = 0
        self.routes = set()
        self.lock = threading.Lock()  # the validators' resolvers are not thread-safe

    def __call__(self, method, path, status, headers, body):
        with self.lock:
            self.n += 1
            tpl, op = operation(method, path)
            if op:
                self.routes.add((op["operationId"], status))
            for e in check(method, path, status, headers, body):
                self.T.check(False, "openapi: " + e)

    def summary(self):
        self.T.check(self.n > 0, "openapi: answers were checked")
        print("openapi: %d answers checked against their schemas, %d operation/status pairs" % (self.n, len(self.routes)))


def install(T):
    """Checks every Server.request of this process against the document."""
    rec = Recorder(T)
    server_lib.Server.on_response = rec
    return rec
