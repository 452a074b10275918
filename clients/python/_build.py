"""A minimal PEP 517 build backend for the cranedyn client, standard
library only, so that `pip install ./clients/python` needs no download.
It builds a pure-Python wheel of the cranedyn package (and an sdist)."""
import base64
import hashlib
import io
import os
import re
import tarfile
import zipfile

HERE = os.path.dirname(os.path.abspath(__file__))


def _version():
    with open(os.path.join(HERE, "cranedyn", "__init__.py")) as f:
        return re.search(r'__version__ = "([^"]+)"', f.read()).group(1)


NAME = "cranedyn"


def _metadata():
    with open(os.path.join(HERE, "README.md")) as f:
        readme = f.read()
    return ("Metadata-Version: 2.1\nName: %s\nVersion: %s\n"
            "Summary: Client of the cranedyn service: loader crane dynamics on flexible supports\n"
            "Requires-Python: >=3.8\nProvides-Extra: arrays\nRequires-Dist: numpy; extra == \"arrays\"\n"
            "Provides-Extra: frames\nRequires-Dist: pandas; extra == \"frames\"\n"
            "Description-Content-Type: text/markdown\n\n%s" % (NAME, _version(), readme))


def _files():
    pkg = os.path.join(HERE, NAME)
    return sorted(os.path.join(NAME, f) for f in os.listdir(pkg) if f.endswith(".py"))


def get_requires_for_build_wheel(config_settings=None):
    return []


def get_requires_for_build_sdist(config_settings=None):
    return []


def get_requires_for_build_editable(config_settings=None):
    return []


def _wheel(wheel_directory, entries):
    dist = "%s-%s.dist-info" % (NAME, _version())
    name = "%s-%s-py3-none-any.whl" % (NAME, _version())
    record = []

    def add(z, arc, data):
        z.writestr(zipfile.ZipInfo(arc, (2020, 1, 1, 0, 0, 0)), data)
        digest = base64.urlsafe_b64encode(hashlib.sha256(data).digest()).rstrip(b"=").decode()
        record.append("%s,sha256=%s,%d" % (arc, digest, len(data)))
    with zipfile.ZipFile(os.path.join(wheel_directory, name), "w", zipfile.ZIP_DEFLATED) as z:
        for arc, data in entries:
            add(z, arc, data)
        add(z, dist + "/METADATA", _metadata().encode())
        add(z, dist + "/WHEEL", b"Wheel-Version: 1.0\nGenerator: cranedyn _build\nRoot-Is-Purelib: true\nTag: py3-none-any\n")
        add(z, dist + "/top_level.txt", (NAME + "\n").encode())
        record.append(dist + "/RECORD,,")
        z.writestr(zipfile.ZipInfo(dist + "/RECORD", (2020, 1, 1, 0, 0, 0)), "\n".join(record) + "\n")
    return name


def build_wheel(wheel_directory, config_settings=None, metadata_directory=None):
    entries = []
    for rel in _files():
        with open(os.path.join(HERE, rel), "rb") as f:
            entries.append((rel.replace(os.sep, "/"), f.read()))
    return _wheel(wheel_directory, entries)


def build_editable(wheel_directory, config_settings=None, metadata_directory=None):
    """A wheel holding only a .pth file that points at this folder."""
    return _wheel(wheel_directory, [(NAME + "_editable.pth", (HERE + "\n").encode())])


def build_sdist(sdist_directory, config_settings=None):
    base = "%s-%s" % (NAME, _version())
    name = base + ".tar.gz"
    with tarfile.open(os.path.join(sdist_directory, name), "w:gz") as t:
        for rel in _files() + ["pyproject.toml", "_build.py", "README.md"]:
            t.add(os.path.join(HERE, rel), arcname=base + "/" + rel)
        info = tarfile.TarInfo(base + "/PKG-INFO")
        data = _metadata().encode()
        info.size = len(data)
        t.addfile(info, io.BytesIO(data))
    return name
