"""The client, its results and its one exception type."""
import base64
import json
import os
import time
import urllib.error
import urllib.parse
import urllib.request

IMAGES = ("initial", "final", "configurations", "trajectory", "z", "drives", "supports", "base", "profiles")
STUDY_CHARTS = ("z", "drives", "supports", "base")


class CranedynError(Exception):
    """An error answer of the service (an RFC 9457 problem document), or a
    failure to reach it.

    Attributes: ``status`` (HTTP status, 0 when the service could not be
    reached), ``type`` (``urn:cranedyn:problem:<slug>``), ``title``,
    ``detail``, ``errors`` (every broken rule of a spec or study as a list of
    ``{"path": "links[3].mass", "rule": "must be > 0"}``), and ``problem``,
    the whole document (with ``line``/``column`` of a JSON syntax error,
    ``id`` and ``t`` (s) of a failed run, ...).
    """

    def __init__(self, status, problem=None, message=None):
        self.status = status
        self.problem = problem or {}
        self.type = self.problem.get("type", "")
        self.title = self.problem.get("title", "")
        self.detail = self.problem.get("detail", message or "")
        self.errors = list(self.problem.get("errors", []))
        text = "%s %s: %s" % (status, self.title, self.detail) if status else (message or "")
        if self.errors:
            text += "".join("\n  %s: %s" % (e.get("path", ""), e.get("rule", "")) for e in self.errors[:20])
        super().__init__(text)


def _lookup(doc, path):
    """The member of doc at a dot path ("points.Pk1.z"); KeyError if absent."""
    cur = doc
    for part in path.split("."):
        if isinstance(cur, list):
            cur = cur[int(part)]
        elif isinstance(cur, dict) and part in cur:
            cur = cur[part]
        else:
            raise KeyError("%s: no %r" % (path, part))
    return cur


def _unit(units, path):
    """Unit of the number at path by a units object: an exact key, else a
    key whose "*" parts stand for any one key."""
    if path in units:
        return units[path]
    parts = path.split(".")
    for key, unit in units.items():
        kp = key.split(".")
        if len(kp) == len(parts) and all(a == "*" or a == b for a, b in zip(kp, parts)):
            return unit
    return None


def _array(values):
    """A numpy array when numpy is installed (None -> nan), else the list."""
    try:
        import numpy
    except ImportError:
        return list(values)
    return numpy.array([float("nan") if v is None else v for v in values], dtype=float)


class Client:
    """A connection to one cranedyn service.

    url: the service's root (``make run`` serves http://127.0.0.1:8080).
    token: the bearer token when the service runs with ``--token``.
    timeout: seconds to wait for one answer (a synchronous run of the
    reference crane takes well under a second; a study or a report longer).
    retries: how often to try again when the service is busy (503), each
    time after its ``Retry-After`` (capped at max_wait seconds).
    """

    def __init__(self, url="http://127.0.0.1:8080", token=None, timeout=300.0, retries=8, max_wait=30.0):
        self.url = url.rstrip("/")
        self.token = token
        self.timeout = timeout
        self.retries = retries
        self.max_wait = max_wait

    # ------------------------------------------------------------ transport
    def request(self, method, path, body=None, query=None, accept=None):
        """(status, headers, bytes) of one call; CranedynError on an error answer.
        body: a dict/list (sent as JSON) or bytes; query: dict of parameters."""
        url = self.url + path
        if query:
            url += "?" + urllib.parse.urlencode(query)
        data = None
        headers = {}
        if body is not None:
            data = body if isinstance(body, bytes) else json.dumps(body).encode()
            headers["Content-Type"] = "application/json"
        if accept:
            headers["Accept"] = accept
        if self.token:
            headers["Authorization"] = "Bearer " + self.token
        attempt = 0
        while True:
            req = urllib.request.Request(url, data=data, method=method, headers=headers)
            try:
                with urllib.request.urlopen(req, timeout=self.timeout) as r:
                    return r.status, dict((k.lower(), v) for k, v in r.headers.items()), r.read()
            except urllib.error.HTTPError as e:
                raw = e.read()
                if e.code == 503 and attempt < self.retries:
                    attempt += 1
                    try:
                        wait = float(e.headers.get("Retry-After", "1"))
                    except ValueError:
                        wait = 1.0
                    time.sleep(max(0.05, min(wait, self.max_wait)))
                    continue
                try:
                    problem = json.loads(raw)
                except ValueError:
                    problem = {"detail": raw.decode(errors="replace")[:500]}
                raise CranedynError(e.code, problem) from None
            except (urllib.error.URLError, OSError) as e:
                reason = getattr(e, "reason", e)
                raise CranedynError(0, message="cannot reach %s: %s" % (self.url, reason)) from None

    def _json(self, method, path, body=None, query=None):
        status, headers, raw = self.request(method, path, body, query)
        return status, headers, json.loads(raw)

    @staticmethod
    def _spec(spec):
        """The body of a spec (or study) given as a dict, the path of a JSON
        file, or JSON text (sent as it is: the service reports its syntax
        errors with line and column)."""
        if isinstance(spec, dict):
            return spec
        if isinstance(spec, os.PathLike) or (isinstance(spec, str) and not spec.lstrip().startswith(("{", "[")) and os.path.exists(spec)):
            with open(spec, "rb") as f:
                return f.read()
        if isinstance(spec, str):
            return spec.encode()
        if isinstance(spec, bytes):
            return spec
        raise TypeError("a spec is a dict, JSON text or a file name")

    # ------------------------------------------------------------ the API
    def health(self):
        """The service's state: version, workers, queue and store."""
        return self._json("GET", "/api/v1/health")[2]

    def examples(self):
        """Names of the built-in example specs ("reference", "rigid", ...)."""
        return [e["name"] for e in self._json("GET", "/api/v1/examples")[2]["examples"]]

    def example(self, name="reference"):
        """A built-in example spec as a dict; "reference" is the paper's crane."""
        return self._json("GET", "/api/v1/examples/" + urllib.parse.quote(name))[2]

    def schema(self, name):
        """A JSON Schema of the contract: spec, result, study, study-result, modes, problem."""
        return self._json("GET", "/api/v1/schemas/%s.json" % urllib.parse.quote(name))[2]

    def validate(self, spec):
        """Every broken rule of spec as a list of {"path", "rule"} (empty when
        valid). A spec that is not JSON raises CranedynError."""
        return self._json("POST", "/api/v1/validate", self._spec(spec))[2]["errors"]

    def simulate(self, spec, images=False):
        """Runs spec and waits for its result (a Result). images=True also
        renders the nine pictures and brings them along (result.image(name)).
        A spec with errors raises CranedynError with .errors; so does a run
        that failed (its .problem names the time, s, and the coordinate)."""
        query = {"images": "inline"} if images else None
        return Result(self, self._json("POST", "/api/v1/simulations", self._spec(spec), query)[2])

    def submit(self, spec):
        """Queues spec and returns at once with a Job; job.wait() gives the Result."""
        return Job(self, self._json("POST", "/api/v1/simulations", self._spec(spec), {"async": "1"})[2])

    def simulation(self, id):
        """The stored run with this id (a Result; it may still be queued or running)."""
        return Result(self, self._json("GET", "/api/v1/simulations/" + id)[2])

    def modes(self, run):
        """Natural frequencies (Hz) and mode shapes of a run's spec (a Result,
        a Job or an id), linearised at its initial equilibrium, drives locked:
        {"frequencies_hz": [...], "modes": [{"frequency_hz", "shape", "picture"}]}."""
        return self._json("GET", "/api/v1/simulations/%s/modes" % _id(run))[2]

    def submit_study(self, study):
        """Queues a study (a dict as docs/studies.md, or a built-in name:
        "rigid-vs-flexible", "stiffness-by-fixing-point"); returns a StudyJob."""
        builtin = isinstance(study, str) and not study.lstrip().startswith("{") and not os.path.exists(study)
        body = {"builtin": study} if builtin else self._spec(study)
        return StudyJob(self, self._json("POST", "/api/v1/studies", body)[2])

    def study(self, study, progress=None, timeout=None):
        """Runs a study and waits for its comparison (a Study). progress: a
        callable given (fraction done, status) as the runs finish."""
        return self.submit_study(study).wait(progress=progress, timeout=timeout)

    def report(self, what, fmt="pdf"):
        """The engineering report (bytes of a PDF, or of one HTML file with
        fmt="html") of a spec (run first), a Result, a Study or StudyJob, or
        {"simulation": id} / {"study_id": id} / {"study": study}."""
        if isinstance(what, (Result, Job)):
            body = {"simulation": what.id}
        elif isinstance(what, (Study, StudyJob)):
            body = {"study_id": what.id}
        else:
            body = what if isinstance(what, dict) else self._spec(what)
        return self.request("POST", "/api/v1/reports", body, {"format": fmt})[2]


def _id(x):
    return x if isinstance(x, str) else x.id


class Result:
    """One run: ``id``, ``status`` ("done", "failed", or "queued"/"running"
    for a run not ended), ``summary`` (a dict as in the JSON: peak drive
    forces in N m or N with their times in s, support force ranges in N,
    largest tilt in deg, ...), ``data`` (the whole result: t, points, q,
    qd, drives, sdes, energy, summary, meta, units), ``spec_hash``."""

    def __init__(self, client, doc):
        self.client = client
        self.doc = doc
        self.id = doc["id"]
        self.status = doc.get("status")
        self.spec_hash = doc.get("spec_hash")
        self.data = doc.get("result") or {}
        self._csv = None
        self._png = {}
        for name, v in (doc.get("images") or {}).items():
            if not v.startswith("/"):  # ?images=inline: base64 PNG
                self._png[name] = base64.b64decode(v)

    def __repr__(self):
        return "<cranedyn.Result %s %s>" % (self.id[:8], self.status)

    @property
    def summary(self):
        """The result's summary (units in self.units)."""
        return self.data.get("summary", {})

    @property
    def units(self):
        """Field path -> unit ("points.*.*": "m", "drives.boom": "N m", ...)."""
        return self.data.get("units", {})

    @property
    def meta(self):
        """Engine, version, build, spec hash and integrator settings."""
        return self.data.get("meta", {})

    @property
    def t(self):
        """Output times, s."""
        return _array(self.data.get("t", []))

    def unit(self, path):
        """Unit of the number(s) at a dot path, e.g. unit("drives.boom") -> "N m"."""
        return _unit(self.units, path)

    def series(self, path):
        """The series at a dot path ("points.Pk1.z" m, "q.boom" deg,
        "drives.telescope" N, "sdes.E1.z" N, "energy.kinetic" J), one value
        per self.t: a numpy array when numpy is installed, else a list."""
        v = _lookup(self.data, path)
        if not isinstance(v, list):
            raise KeyError("%s is not a series" % path)
        return _array(v)

    def csv(self):
        """The series as CSV text; the header names each column's unit (t_s, z_m, P_boom_Nm, ...)."""
        if self._csv is None:
            self._csv = self.client.request("GET", "/api/v1/simulations/%s/result.csv" % self.id)[2].decode()
        return self._csv

    def frame(self):
        """The CSV as a pandas DataFrame when pandas is installed, else a dict
        of column name -> list of floats (None for an empty cell)."""
        text = self.csv()
        try:
            import pandas
        except ImportError:
            lines = text.splitlines()
            cols = lines[0].split(",")
            rows = [[float(x) if x else None for x in ln.split(",")] for ln in lines[1:] if ln]
            return {c: [r[i] for r in rows] for i, c in enumerate(cols)}
        import io
        # round_trip: each cell the same double as in the JSON (the CSV
        # writes the shortest decimal that reads back to it)
        return pandas.read_csv(io.StringIO(text), float_precision="round_trip")

    def image(self, name):
        """PNG bytes of one picture: initial, final, configurations,
        trajectory, z, drives, supports, base, profiles."""
        if name not in self._png:
            self._png[name] = self.client.request("GET", "/api/v1/simulations/%s/images/%s.png" % (self.id, name))[2]
        return self._png[name]

    def modes(self):
        """Natural frequencies and mode shapes of this run's spec (see Client.modes)."""
        return self.client.modes(self)

    def report(self, fmt="pdf"):
        """This run's report: bytes of a PDF, or of an HTML file with fmt="html"."""
        return self.client.report(self, fmt)

    def save(self, folder, images=True):
        """Writes result.json, result.csv and (images=True) the nine PNGs to
        folder (made if missing); returns the list of files written."""
        os.makedirs(folder, exist_ok=True)
        out = []

        def put(name, data, mode="wb"):
            path = os.path.join(folder, name)
            with open(path, mode) as f:
                f.write(data)
            out.append(path)
        put("result.json", json.dumps(self.doc, indent=1), "w")
        put("result.csv", self.csv(), "w")
        for name in IMAGES if images else ():
            put(name + ".png", self.image(name))
        return out


class _Pollable:
    """A queued job the service reports on: refresh() and wait()."""

    path = ""

    def __init__(self, client, doc):
        self.client = client
        self.doc = doc
        self.id = doc["id"]

    @property
    def status(self):
        return self.doc.get("status")

    @property
    def progress(self):
        """Fraction done, 0..1."""
        return self.doc.get("progress", 0)

    def refresh(self):
        self.doc = self.client._json("GET", self.path + self.id)[2]
        return self

    def _wait(self, progress, poll, timeout):
        start = time.monotonic()
        last = None
        while True:
            if progress and (self.progress, self.status) != last:
                last = (self.progress, self.status)
                progress(self.progress, self.status)
            if self.status in ("done", "failed"):
                return self.doc
            if timeout is not None and time.monotonic() - start > timeout:
                raise CranedynError(0, message="%s still %s after %g s" % (self.id, self.status, timeout))
            time.sleep(poll)
            self.refresh()


class Job(_Pollable):
    """An asynchronous run (Client.submit): ``id``, ``status``, ``progress``."""

    path = "/api/v1/simulations/"

    def __repr__(self):
        return "<cranedyn.Job %s %s %.0f%%>" % (self.id[:8], self.status, 100 * self.progress)

    def wait(self, progress=None, poll=0.1, timeout=None):
        """Waits for the run to end and returns its Result. progress: a
        callable given (fraction of the steps done, status) whenever they
        change; timeout in s (None: no limit)."""
        return Result(self.client, self._wait(progress, poll, timeout))


class StudyJob(_Pollable):
    """A queued study (Client.submit_study): ``id``, ``status``, ``progress``."""

    path = "/api/v1/studies/"

    def __repr__(self):
        return "<cranedyn.StudyJob %s %s %.0f%%>" % (self.id[:8], self.status, 100 * self.progress)

    def wait(self, progress=None, poll=0.2, timeout=None):
        """Waits for every run of the study and returns the Study. progress:
        a callable given (runs done / runs total, status)."""
        return Study(self.client, self._wait(progress, poll, timeout))


class Study:
    """A study's comparison: ``id``, ``status``, ``name``, ``variants`` (a
    list of {label, changes, status, result: {summary, meta, units},
    deviation_from_rigid: {point: m, ..., max: m}}), ``data`` (the whole
    comparison)."""

    def __init__(self, client, doc):
        self.client = client
        self.doc = doc
        self.id = doc["id"]
        self.status = doc.get("status")
        self.data = doc.get("result") or {}
        self.name = self.data.get("study", doc.get("study"))
        self.variants = self.data.get("variants", [])

    def __repr__(self):
        return "<cranedyn.Study %s %r, %d variants>" % (self.id[:8], self.name, len(self.variants))

    def labels(self):
        """The variants' labels, in order."""
        return [v["label"] for v in self.variants]

    def deviations(self):
        """label -> {point: largest distance from the rigid twin over the run, m; "max": m}
        (the paper's tables 3 and 4); variants without a twin comparison are left out."""
        return {v["label"]: v["deviation_from_rigid"] for v in self.variants if "deviation_from_rigid" in v}

    def variant(self, k):
        """Variant k with its whole spec and whole result: (spec dict, result dict)."""
        doc = self.client._json("GET", "/api/v1/studies/%s/variants/%d" % (self.id, k))[2]
        return doc.get("spec"), doc.get("result")

    def image(self, name):
        """PNG bytes of an overlay chart of the variants: z, drives, supports, base."""
        return self.client.request("GET", "/api/v1/studies/%s/images/%s.png" % (self.id, name))[2]

    def report(self, fmt="pdf"):
        """The study's report: bytes of a PDF, or of an HTML file with fmt="html"."""
        return self.client.report(self, fmt)
