"""The validator (the engine's reader, through POST /api/v1/validate) and schemas/spec.json agree: every
bad spec of the engine's table (tests/engine/test_spec.c), its good
mutations, the hostile specs of server_hostile.py and the fuzz corpus go
through both. A spec the schema refuses must be refused by the validator;
a spec only the validator refuses must break only rules of SEMANTIC below,
the ones a JSON Schema cannot state. Each bad-table case's expected rule
must be one the schema catches or one of SEMANTIC."""
import copy
import glob
import json
import os
import re
import subprocess
import sys
import traceback

sys.path.insert(0, os.path.dirname(__file__))
import openapi_check  # noqa: E402
import schema_lib  # noqa: E402
import server_hostile  # noqa: E402  (its table; importing runs nothing else)
from server_lib import ROOT, Checks, Server, reference_spec  # noqa: E402

T = Checks()
ok = T.check

# Rules the validator checks that the schema cannot say, with the reason.
SEMANTIC = [
    ("used twice", "names unique among the links, points, SDEs, loads: uniqueItems compares whole items, not one member"),
    ("unknown link", "a point's link must name a link of the same document (a reference)"),
    ("unknown point", "a load's point must name a point of the same document (a reference)"),
    ("not positive definite", "inertia: a property of the eigenvalues of the 3x3 tensor"),
    ("not positive semi-definite", "load inertia: the same"),
    ("triangle inequality", "inertia: I1 + I2 >= I3 of the principal moments"),
    ("must be >= dt", "simulation.output_dt against simulation.dt (two fields)"),
    ("more than the limit of", "t_end / dt against the step limit (two fields and a server setting)"),
    ("must be >= (gamma + 1/2)^2 / 4", "Newmark stability: beta against gamma (two fields)"),
    ("must be > t0", "drive.t1 against drive.t0 (the schema says only t1 > 0)"),
    ("must be >= the time before it", "table times non-decreasing (order of an array)"),
    ("at most twice", "a table time repeated at most twice (order of an array)"),
    ("as many entries as t", "table acc as long as t (two arrays)"),
    ("contradicts the drive", "a driven link's initial against its profile's value at t = 0"),
    ("must be valid UTF-8", "text encoding, below the JSON data model a schema sees"),
    ("must be finite", "1e999 reads as infinity; JSON Schema numbers have no finiteness keyword"),
    ("duplicate key", "a JSON object with a key twice: the data model a schema sees has one"),
    ("links besides the base", "the number of links against a limit the caller sets (a server setting)"),
    ("malformed JSON", "a lone surrogate escape (\\ud800): RFC 8259 leaves it undefined; cJSON refuses it, Python's reader takes it"),
    ("too many errors", "the cap on the error list, not a rule of the spec"),
]


def semantic(rule):
    return any(s in rule for s, _ in SEMANTIC)


def c_string(lit):
    """Value of a C string literal body (escapes \\" \\\\ \\n \\xNN)."""
    out = bytearray()
    i = 0
    while i < len(lit):
        ch = lit[i]
        if ch == "\\":
            nx = lit[i + 1]
            if nx == "x":
                m = re.match(r"[0-9a-fA-F]{1,2}", lit[i + 2:])
                out.append(int(m.group(0), 16))
                i += 2 + len(m.group(0))
                continue
            out += {"n": b"\n", "t": b"\t", "\\": b"\\", '"': b'"'}[nx]
            i += 2
            continue
        out += ch.encode()
        i += 1
    return bytes(out)


STR = r'"((?:[^"\\]|\\.)*)"'
ARG = r'(?:NULL|(?:%s\s*)+)' % STR


def c_args(text):
    """The C arguments (string literals, possibly adjacent, or NULL) of one table row."""
    out = []
    for m in re.finditer(ARG, text):
        a = m.group(0)
        out.append(None if a == "NULL" else b"".join(c_string(x) for x in re.findall(STR, a)))
    return out


def c_table(name):
    """Rows of the C array `name` in tests/engine/test_spec.c."""
    src = open(os.path.join(ROOT, "tests", "engine", "test_spec.c")).read()
    body = re.search(r"%s\[\]\s*(?:\[2\])?\s*=\s*\{(.*?)\n\s*\};" % re.escape(name), src, re.S).group(1)
    body = re.sub(r"/\*.*?\*/", "", body, flags=re.S)
    rows = re.findall(r"\{((?:[^{}\"]|%s)*)\}" % STR, body)
    return [c_args(r if isinstance(r, str) else r[0]) for r in rows]


def mutate(ptr, value):
    """The reference spec with the JSON pointer ptr set to value (bytes of JSON) or deleted."""
    s = copy.deepcopy(reference_spec())
    keys = ptr.decode().split("/")
    cur = s
    for k in keys[:-1]:
        cur = cur[int(k)] if isinstance(cur, list) else cur[k]
    last = keys[-1]
    if isinstance(cur, list):
        last = int(last)
    if value is None:
        del cur[last]
        return json.dumps(s).encode()
    try:
        v = json.loads(value.decode())
    except UnicodeDecodeError:  # invalid UTF-8: put the bytes into the text as they are
        cur[last] = "\x00MARK\x00"
        return json.dumps(s).encode().replace(b'"\\u0000MARK\\u0000"', value)
    cur[last] = v
    return json.dumps(s).encode()


SERVER = None  # the validator: POST /api/v1/validate of a real crane-server (the engine's reader)


def validate_api(body):
    """(valid, [rules], malformed) from the service's validator."""
    st, _, raw = SERVER.request("POST", "/api/v1/validate", body=body, headers={"Content-Type": "application/json"})
    doc = json.loads(raw)
    if st == 400:
        return False, [e["rule"] for e in doc.get("errors", [])], True
    if not ok(st == 200, "validate answers 200 or 400, not %d" % st):
        return False, [], True
    return doc["valid"], [e["rule"] for e in doc["errors"]], False


V = schema_lib.named("spec.json")


def schema_verdict(body):
    """(valid, errors) of the schema, or None when the text is not JSON to a JSON Schema
    validator (not UTF-8, NaN, nesting Python refuses)."""
    try:
        doc = json.loads(body.decode("utf-8"), parse_constant=lambda c: (_ for _ in ()).throw(ValueError(c)))
    except (UnicodeDecodeError, ValueError, RecursionError):
        return None
    errs = schema_lib.errors(V, doc)
    return not errs, errs


def compare(name, body, expect_rule=None):
    cli_ok, rules, malformed = validate_api(body)
    sv = schema_verdict(body)
    if malformed:  # not JSON to the engine's reader: not a spec for either (or a case of SEMANTIC)
        ok(sv is None or all(semantic(r) for r in rules), "%s: malformed to the reader, JSON to Python: %s" % (name, rules))
        return
    if sv is None:  # not JSON to Python either: the validator must refuse it
        ok(not cli_ok, "%s: not JSON, yet valid" % name)
        return
    s_ok, s_errs = sv
    if not s_ok:
        ok(not cli_ok, "%s: the schema refuses what the validator takes: %s" % (name, s_errs))
    elif not cli_ok:
        silent = [r for r in rules if not semantic(r)]
        ok(not silent, "%s: the validator refuses rules the schema takes and SEMANTIC does not list: %s" % (name, silent))
    else:
        ok(True, name)
    if expect_rule is not None:
        ok(semantic(expect_rule) or not s_ok,
           "%s: expected rule %r is neither caught by the schema nor in SEMANTIC" % (name, expect_rule))


def lint_openapi():
    """Every operation of server/openapi.json has a unique operationId,
    typed bodies (every JSON content a schema whose references resolve),
    an example, and its errors as problem documents."""
    doc = openapi_check.DOC
    ids = []
    for path, item in doc["paths"].items():
        for method, op in item.items():
            name = "%s %s" % (method.upper(), path)
            ids.append(op.get("operationId"))
            ok(op.get("operationId"), name + ": operationId")
            media = []
            if method == "post":
                rb = op.get("requestBody", {}).get("content", {}).get("application/json", {})
                ok("schema" in rb and (rb.get("examples") or rb.get("example")), name + ": typed request body with examples")
                media.append(rb)
            has_example = bool(media and (media[0].get("examples") or media[0].get("example")))
            for code, r in op["responses"].items():
                for ctype, m in r.get("content", {}).items():
                    ok("schema" in m, "%s %s %s: a schema" % (name, code, ctype))
                    if ctype.endswith("json"):
                        try:
                            openapi_check._validator(m["schema"]).is_valid({})  # resolves its references
                            ok(True, name)
                        except Exception as e:  # an unresolvable $ref
                            ok(False, "%s %s: schema does not resolve: %s" % (name, code, e))
                    if code >= "400":
                        ok(ctype == "application/problem+json", "%s %s: a problem document" % (name, code))
                    has_example |= "example" in m or "examples" in m
            ok(has_example, name + ": an example")
            errors = [c for c in op["responses"] if c >= "400"]
            ok(errors, name + ": its error answers")
    ok(len(ids) == len(set(ids)), "operationIds are unique")
    ok(doc["openapi"].startswith("3.1") and "shared/" not in json.dumps(doc), "OpenAPI 3.1, nothing outside the clone")
    # the examples given as values are valid by their schemas
    for path, item in doc["paths"].items():
        for method, op in item.items():
            rb = op.get("requestBody", {}).get("content", {}).get("application/json", {})
            for k, ex in rb.get("examples", {}).items():
                if "value" in ex:
                    v = openapi_check._validator(rb["schema"])
                    valid = not schema_lib.errors(v, ex["value"])
                    ok(valid == (k != "broken"), "%s %s example %s by its schema" % (method, path, k))
            for code, r in op["responses"].items():
                for ctype, m in r.get("content", {}).items():
                    exs = [m["example"]] if "example" in m else [e["value"] for e in m.get("examples", {}).values() if "value" in e]
                    for ex in exs:
                        if ctype.endswith("json"):
                            errs = schema_lib.errors(openapi_check._validator(m["schema"]), ex)
                            ok(not errs, "%s %s %s example by its schema: %s" % (method, path, code, errs))


    for name, r in doc["components"].get("responses", {}).items():  # NotFound, MethodNotAllowed
        for ctype, m in r["content"].items():
            errs = schema_lib.errors(openapi_check._validator(m["schema"]), m.get("example"))
            ok("example" in m and not errs and ctype == "application/problem+json",
               "components.responses.%s: a problem with a valid example: %s" % (name, errs))


def cli_outputs():
    """What cranesim run and cranesim study write is valid by result.json and study-result.json."""
    from server_lib import CLI, OUT, short_spec
    spec = os.path.join(OUT, "schema-rules-spec.json")
    with open(spec, "w") as f:
        json.dump(short_spec(0.1), f)
    out = os.path.join(OUT, "schema-rules-result.json")
    p = subprocess.run([CLI, "run", spec, "-o", out], capture_output=True, timeout=120)
    ok(p.returncode == 0, "cranesim run")
    with open(out) as f:
        res = json.load(f)
    ok(not schema_lib.errors(schema_lib.named("result.json"), res), "cranesim run output by result.json: %s"
       % schema_lib.errors(schema_lib.named("result.json"), res))
    out = os.path.join(OUT, "schema-rules-study.json")
    p = subprocess.run([CLI, "study", "rigid-vs-flexible", "-o", out], capture_output=True, timeout=300)
    ok(p.returncode == 0, "cranesim study")
    with open(out) as f:
        st = json.load(f)
    errs = schema_lib.errors(schema_lib.named("study-result.json"), st)
    ok(not errs, "cranesim study output by study-result.json: %s" % errs)
    names = schema_lib.SCHEMAS
    ok(sorted(names) == ["modes.json", "problem.json", "result.json", "spec.json", "study-result.json", "study.json"],
       "the six schemas: %s" % sorted(names))
    # the built-in studies (engine/study.c) and the example of docs/studies.md are valid studies
    src = open(os.path.join(ROOT, "engine", "study.c")).read()
    body = re.search(r"builtin_json\[\]\s*=\s*\{(.*?)\};", src, re.S).group(1)
    studies = [json.loads(b"".join(c_string(x) for x in re.findall(STR, a))) for a in (m.group(0) for m in re.finditer(r"(?:%s\s*)+" % STR, body))]
    md = open(os.path.join(ROOT, "docs", "studies.md")).read()
    studies.append(json.loads(re.search(r"```json\n(.*?)```", md, re.S).group(1)))
    ok(len(studies) == 3, "three studies read")
    for st in studies:
        errs = schema_lib.errors(schema_lib.named("study.json"), st)
        ok(not errs, "study %r by study.json: %s" % (st.get("name"), errs))


def run_all():
    bad = c_table("BAD")
    ok(len(bad) >= 30, "the bad table was read (%d rows)" % len(bad))
    caught = 0
    for i, (ptr, value, path, rule) in enumerate(r[:4] for r in bad):
        body = mutate(ptr, value)
        name = "BAD[%d] %s = %s" % (i, ptr.decode(), value.decode(errors="replace") if value else "deleted")
        compare(name, body, rule.decode(errors="replace"))
        sv = schema_verdict(body)
        caught += bool(sv and not sv[0])
    good = c_table("good")
    ok(len(good) >= 5, "the good table was read (%d rows)" % len(good))
    for i, (ptr, value) in enumerate(good):
        body = mutate(ptr, value)
        sv = schema_verdict(body)
        ok(sv is not None and sv[0], "good[%d] %s: the schema refuses it: %s" % (i, ptr.decode(), sv and sv[1]))
        compare("good[%d]" % i, body)
    for f in sorted(glob.glob(os.path.join(ROOT, "data", "*.json"))):
        body = open(f, "rb").read()
        ok(schema_verdict(body) == (True, []), "%s valid by the schema" % f)
        compare(f, body)
    for name, body, _ in server_hostile.table():
        if not isinstance(body, (str, bytes)):
            body = json.dumps(body)
        if isinstance(body, str):
            body = body.encode()
        if len(body) < 2000000:
            compare("hostile " + name, body)
    cli_outputs()
    for f in sorted(glob.glob(os.path.join(ROOT, "tests", "fuzz", "corpus", "spec", "*"))):
        compare("corpus " + os.path.basename(f), open(f, "rb").read())
    print("bad table: %d of %d refused by the schema too; the rest are rules of SEMANTIC" % (caught, len(bad)))


def main():
    global SERVER
    lint_openapi()
    OPENAPI = openapi_check.install(T)  # the validator's answers are checked against the document too
    SERVER = Server("--workers", "1", "--max-body", "16777216")
    try:
        run_all()
    except Exception:
        traceback.print_exc()
        ok(False, "raised")
    finally:
        code, _ = SERVER.stop()
    ok(code == 0, "server exit")
    OPENAPI.summary()
    T.finish()

if __name__ == "__main__":
    main()
