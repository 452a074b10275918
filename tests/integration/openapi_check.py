"""Checks real answers of crane-server against server/openapi.json: the
operation of the method and path, the documented status, the documented
content type and, for JSON, the body against the response's schema (with
its references into schemas/) by a real JSON Schema validator. A suite
installs it with install(T), and every Server.request is checked."""
import hashlib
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


def operation_id(method, path):
    """The operationId documented for method and path, or None."""
    op = operation(method, path)[1]
    return op["operationId"] if op else None


# A suite under load gets the same answer many times over, differing only
# in its ids and the measured seconds; the validator takes ~0.1 s for a
# short result and ~2 s for a 6 s run's (pure Python), so a body is
# validated once: the key masks each 32-hex id with another 32-hex id and
# each measured time (the envelope's timing.engine_s and json_s, typed
# "number"; the summary's engine_ms, a number or null) with 0, which keeps
# the body exactly as valid as it was.
_ID = re.compile(rb'([/"])[0-9a-f]{32}(?=[/"])')  # an id, as a string or in a link
_TIMING = re.compile(rb'"(engine_s|json_s|engine_ms)":\s*-?[0-9][0-9.eE+-]*')
_clean = set()  # keys of bodies found valid


def _body_key(schema, body):
    masked = _TIMING.sub(rb'"\1":0', _ID.sub(rb"\g<1>" + b"0" * 32, body))
    return id(schema), hashlib.sha256(masked).digest()  # schema: an object of DOC, kept


_lock = threading.RLock()  # the validators' resolvers (their scope stacks) and _clean are shared


def check(method, path, status, headers, body):
    """List of what disagrees with the document (empty when the answer is
    documented); safe to call from several threads."""
    with _lock:
        return _check(method, path, status, headers, body)


def _check(method, path, status, headers, body):
    what = "%s %s -> %d" % (method, path, status)
    tpl, op = operation(method, path)
    ctype = headers.get("content-type", "").split(";")[0].strip()
    if method == "OPTIONS":
        return [] if status in (204, 401, 404) else [what + ": OPTIONS answers 204 (or 404 off the routes)"]
    if op is None or status == 405:
        # an unknown path or a method the route does not take: the document's
        # components.responses NotFound and MethodNotAllowed, and nothing else
        if not (status in (404, 405) and (tpl is None) == (status == 404)):
            return [what + ": neither a route of the document nor its 404/405"]
        resp = DOC["components"]["responses"]["NotFound" if status == 404 else "MethodNotAllowed"]
        if status == 405 and not headers.get("allow"):
            return [what + ": 405 without Allow"]
        media = resp["content"].get(ctype)
        if media is None:
            return [what + ": content type %r, not a problem document" % ctype]
        schema = media["schema"]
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
    for sig_type, sig in (("image/png", b"\x89PNG\r\n\x1a\n"), ("application/pdf", b"%PDF-")):
        if ctype == sig_type and not body.startswith(sig):
            return [what + ": %s that does not start as one" % ctype]
    if not (ctype.endswith("json")):
        return []
    key = _body_key(schema, body if isinstance(body, bytes) else body.encode())
    if key in _clean:
        return []
    try:
        doc = json.loads(body)
    except ValueError as e:
        return [what + ": not JSON: %s" % e]
    errs = schema_lib.errors(_validator(schema), doc, 3)
    if not errs:
        _clean.add(key)
    return [what + ": " + e for e in errs]


class Recorder:
    """Counts the answers checked and the disagreements."""

    def __init__(self, T):
        self.T = T
        self.n = 0
        self.routes = set()

    def __call__(self, method, path, status, headers, body):
        with _lock:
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
