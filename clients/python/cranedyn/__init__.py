"""cranedyn: a Python client of the cranedyn HTTP service.

Standard library only; uses numpy (``Result.series``) and pandas
(``Result.frame``) when they are installed, plain lists when not. Nothing
is fetched at import.

    import cranedyn
    client = cranedyn.Client()                      # http://127.0.0.1:8080 (`make run`)
    spec = client.example("reference")
    result = client.simulate(spec)
    result.summary["drives"]["boom"]["peak"]        # N m
    z = result.series("points.Pk1.z")               # m, one value per result.t (s)

Units are SI with angles in degrees (docs/spec.md); every result names the
unit of each of its numbers in ``result.units`` and ``result.unit(path)``.
"""
from .client import Client, CranedynError, Job, Result, Study, StudyJob

__all__ = ["Client", "CranedynError", "Job", "Result", "Study", "StudyJob"]
__version__ = "0.1.0"
